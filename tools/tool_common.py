"""What the Python scripts under tools/ share: where the project and its
httrack binary are, and running a command that must succeed. Needs only the
Python standard library."""
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

# The scripts that import handtrack run as docs/benchmarks.md prints them, from the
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


# The measurement record whose tables the scripts keep current (between
# HTML comment markers); the README keeps none of them.
BENCHMARKS_DOC = os.path.join(ROOT, "docs", "benchmarks.md")


def add_doc_option(ap):
    """--doc FILE: where a script writes its table (--readme, its old name,
    still works)."""
    ap.add_argument("--doc", "--readme", dest="doc", metavar="FILE",
                    help="write the table into FILE between its markers (the "
                    "tables live in docs/benchmarks.md; --readme is the old name)")


def write_between(doc, name, text):
    """Replaces what stands between <!-- name --> and <!-- /name --> in the
    file doc (docs/benchmarks.md: the tables the scripts keep current);
    exits with a message naming the file when it lacks the markers."""
    body = open(doc).read()
    m0, m1 = "<!-- %s -->" % name, "<!-- /%s -->" % name
    if m0 not in body or m1 not in body or body.index(m1) < body.index(m0):
        sys.exit("%s: %s has no %s ... %s markers (the tables are in %s)"
                 % (os.path.basename(sys.argv[0]), doc, m0, m1,
                    os.path.relpath(BENCHMARKS_DOC)))
    i, j = body.index(m0) + len(m0), body.index(m1)
    open(doc, "w").write(body[:i] + "\n" + text + "\n" + body[j:])
