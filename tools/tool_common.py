"""What the Python scripts under tools/ share: where the project and its
httrack binary are, and running a command that must succeed. Needs only the
Python standard library."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The scripts that import handtrack run as the README prints them, from the
# build tree: its library unless HANDTRACK_LIBRARY names another.
_BUILD_LIB = os.path.join(ROOT, "build", "src", "libhandtrack.so")
if not os.environ.get("HANDTRACK_LIBRARY") and os.path.exists(_BUILD_LIB):
    os.environ["HANDTRACK_LIBRARY"] = _BUILD_LIB


def default_httrack():
    """build/tools/httrack of this checkout, else httrack on the PATH."""
    cand = os.path.join(ROOT, "build", "tools", "httrack")
    return cand if os.path.exists(cand) else "httrack"


def run_checked(cmd):
    """Runs cmd and returns its stdout; when it fails, exits with the
    script's name, the command, its exit status and its stderr."""
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("%s: %s failed (%d): %s" % (os.path.basename(sys.argv[0]), " ".join(cmd),
                                             r.returncode, r.stderr.strip()))
    return r.stdout


def write_between(readme, name, text):
    """Replaces what stands between <!-- name --> and <!-- /name --> in the
    file readme (the tables the scripts keep current in the README)."""
    body = open(readme).read()
    m0, m1 = "<!-- %s -->" % name, "<!-- /%s -->" % name
    i, j = body.index(m0) + len(m0), body.index(m1)
    open(readme, "w").write(body[:i] + "\n" + text + "\n" + body[j:])
