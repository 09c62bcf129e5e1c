"""The README's commands run as printed (a doc test), and the docs' links resolve.

test_readme_blocks_run takes README.md's fenced blocks in document order
and, in one empty temporary folder (so the user guide's examples must make
their own data: a 640x480 frame is rendered, tracked with no pose, drawn):

  ```sh / ```bash   run with bash -euo pipefail; the build's httrack is on
                    PATH, pkg-config finds a handtrack.pc for the build tree
                    (or the installed one), LD_LIBRARY_PATH and
                    HANDTRACK_LIBRARY name the library under test;
  ```python         run with this interpreter (the package under test);
  ```c / ```json    not run by themselves: they must carry a
                    `<!-- doctest: file NAME -->` marker on the line before
                    the fence, are written to NAME, and a later sh block must
                    name NAME (so the README's own commands compile and run
                    the C example, and read the JSON); json is also parsed;
  ```text           shown only (a folder layout).

A block that fails fails the test with its README line, its text, and what
it printed. `<!-- doctest: skip: REASON -->` before a fence leaves that one
block out. Only the setup commands are marked so (the test command,
tools/test_all.sh, runs the suite this test is part of, through .ci/run in
CI, so it cannot run itself; the main job installs packages, builds and
tracks 100 frames, minutes); test_setup_commands checks instead that the
scripts they name exist and that .ci/run runs the second. Any other fence
language, or an indented code block (which would escape this test), fails
test_readme_has_no_unchecked_code.
"""

import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from conftest import BUILD, LIB, REPO

README = REPO / "README.md"
DOCS = [README, *sorted((REPO / "docs").glob("*.md")), REPO / "bindings" / "python" / "README.md"]
RUN_LANGS = {"sh", "bash", "python"}
FILE_LANGS = {"c", "json"}
SHOW_LANGS = {"text"}
MARKER = re.compile(r"^\s*<!--\s*doctest:\s*(skip|file)\b:?\s*(.*?)\s*-->\s*$")
FENCE = re.compile(r"^(\s*)```(\S*)\s*$")


def blocks(text):
    """[(line, lang, marker, arg, body)] of the fenced blocks of a markdown text."""
    lines = text.split("\n")
    out, i = [], 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, lang, start = m.group(1), m.group(2), i
        prev = next((lines[k] for k in range(i - 1, -1, -1) if lines[k].strip()), "")
        mk = MARKER.match(prev)
        body = []
        i += 1
        while i < len(lines) and lines[i].strip() != "```":
            body.append(lines[i][len(indent):] if lines[i].startswith(indent) else lines[i])
            i += 1
        if i == len(lines):
            raise AssertionError("README.md:%d: a fence that is never closed" % (start + 1))
        out.append((start + 1, lang, mk.group(1) if mk else None, mk.group(2) if mk else "",
                    "\n".join(body) + "\n"))
        i += 1
    return out


def readme_blocks():
    return blocks(README.read_text())


def test_readme_has_no_unchecked_code():
    text = README.read_text()
    for line, lang, marker, arg, body in blocks(text):
        assert lang in RUN_LANGS | FILE_LANGS | SHOW_LANGS, (
            "README.md:%d: fence language %r is neither run nor shown by test_readme.py"
            % (line, lang))
        if lang in FILE_LANGS:
            assert marker == "file" and arg, (
                "README.md:%d: a ```%s block needs <!-- doctest: file NAME --> so that a "
                "command uses it" % (line, lang))
        if marker == "skip":
            assert arg, "README.md:%d: a doctest skip says why" % line
    inside = False
    for n, line in enumerate(text.split("\n"), 1):
        if FENCE.match(line) or (inside and line.strip() == "```"):
            inside = not inside
            continue
        assert inside or not re.match(r"^( {4}|\t)\S", line), (
            "README.md:%d: an indented code block is not run by this test; use a fence" % n)


def test_setup_commands():
    skipped = [b for b in readme_blocks() if b[2] == "skip"]
    assert len(skipped) == 1, "only the two setup commands are left out of the doc test"
    cmds = [ln.split("#")[0].split() for ln in skipped[0][4].splitlines() if ln.strip()]
    assert [c[0] for c in cmds] == ["bash", "bash"], cmds
    for c in cmds:
        assert (REPO / c[1]).is_file(), "README names %s, which is not there" % c[1]
    main_job, test_cmd = cmds[0][1], cmds[1][1]
    assert main_job == "tools/main_job.sh"
    ci = (REPO / ".ci" / "run").read_text()
    assert re.search(r"^\s*(exec\s+)?bash\s+%s\s*$" % re.escape(test_cmd), ci, re.M), (
        ".ci/run does not run the README's test command %s" % test_cmd)


def cli_table_commands():
    return re.findall(r"^\| `httrack (\w+)` \|", README.read_text(), re.M)


def test_cli_table_is_every_command(cli):
    table = cli_table_commands()
    out = subprocess.run([cli, "--help"], capture_output=True, text=True, check=True).stdout
    listed = re.findall(r"^  (\w+)\s{2,}", out.split("Commands:")[1], re.M)
    assert sorted(table) == sorted(listed), "README's command table vs httrack --help"
    for cmd in table:
        r = subprocess.run([cli, cmd, "--help"], capture_output=True, text=True)
        assert r.returncode == 0 and "usage: httrack %s" % cmd in r.stdout, (cmd, r.stderr)


def _pkg_config_env(tmp, env):
    """PKG_CONFIG_PATH with a handtrack.pc for the build tree under test (the
    installed handtrack.pc itself is tests/external_client.sh's)."""
    if BUILD is None:
        if subprocess.run(["pkg-config", "--exists", "handtrack"], env=env).returncode:
            pytest.skip("the library is not in a build tree and handtrack.pc is not installed")
        return env
    pc = tmp / ".pkgconfig"
    pc.mkdir()
    (pc / "handtrack.pc").write_text(
        "Name: handtrack\nDescription: the build tree under test\nVersion: 0\n"
        "Cflags: -I%s -I%s\nLibs: -L%s -lhandtrack\n"
        % (REPO / "include", BUILD / "include", LIB.parent))
    return dict(env, PKG_CONFIG_PATH=str(pc))


def test_readme_blocks_run(cli, tmp_path):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler for the README's C example")
    lib_dir = str(LIB.parent) if LIB is not None else ""
    # PATH: the build's httrack, then this interpreter's bin/ (the README's
    # `python -m handtrack.record` is the package under test)
    env = dict(os.environ, PATH=os.pathsep.join([
        os.path.dirname(os.path.abspath(cli)), os.path.dirname(sys.executable),
        os.environ.get("PATH", "")]))
    if LIB is not None:
        env["HANDTRACK_LIBRARY"] = str(LIB)
        env["LD_LIBRARY_PATH"] = lib_dir + os.pathsep + os.environ.get("LD_LIBRARY_PATH", "")
    env = _pkg_config_env(tmp_path, env)
    ran, files, later_sh = 0, [], []
    for line, lang, marker, arg, body in readme_blocks():
        where = "README.md:%d" % line
        if marker == "skip" or lang in SHOW_LANGS:
            continue
        if marker == "file":
            if lang == "json":
                json.loads(body)
            (tmp_path / arg).write_text(body)
            files.append((where, arg, len(later_sh)))
            continue
        if lang == "python":
            script = tmp_path / (".readme_%d.py" % line)
            script.write_text(body)
            cmd = [sys.executable, str(script)]
        else:
            cmd = ["bash", "-euo", "pipefail", "-c", body]
            later_sh.append(body)
        r = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=300)
        assert r.returncode == 0, "%s: the ```%s block failed (exit %d):\n%s\n--- stdout\n%s" \
            "\n--- stderr\n%s" % (where, lang, r.returncode, body, r.stdout, r.stderr)
        ran += 1
    assert ran >= 4, "the README's examples were not found"
    for where, name, k in files:
        assert any(re.search(r"(^|[\s/])%s\b" % re.escape(name), b) for b in later_sh[k:]), (
            "%s: no later sh block uses %s, so nothing checks it" % (where, name))
    # What the user guide's example promises, against the pose that drew the
    # frame: the hand found with no pose given, its overlay a picture.
    from PIL import Image

    import handtrack as ht

    drawn = re.search(r"httrack render --camera mycam/camera.json(.*?)-o", README.read_text(),
                      re.S).group(1)
    want = {k: float(v) for k, v in re.findall(r"-p (\w+)=([-\d.]+)", drawn)}
    got = ht.read_poses_csv(tmp_path / "mycam-out" / "poses.csv")
    assert got.shape == (1, 26)
    assert abs(got[0, ht.Pose.index("palm_tz")] - want["palm_tz"]) < 15
    truth = ht.keypoints(ht.Pose(**want))
    assert np.abs(ht.keypoints(ht.Pose(got[0])) - truth).max() < 25
    with Image.open(tmp_path / "mycam-pics" / "000000.png") as im:
        assert im.mode == "RGB" and im.width > 200 and im.height > 200
    # "Seeing, sharing and scaling a run": a video of its 12 frames, a
    # recording, and the batch's results the same as the run it repeats
    n = len(ht.read_poses_csv(tmp_path / "walk-out" / "poses.csv"))
    assert n == 12
    with Image.open(tmp_path / "walk.gif") as im:
        assert im.n_frames == n
    assert (tmp_path / "walk.mp4").stat().st_size > 1000
    assert (tmp_path / "walk.rrd").stat().st_size > 1000
    for name in ("a", "b"):
        assert ((tmp_path / "dataset-out" / name / "poses.csv").read_bytes() ==
                (tmp_path / "walk-out" / "poses.csv").read_bytes())


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")


def anchors(md):
    """GitHub's heading anchors of a markdown file."""
    out = set()
    inside = False
    for line in md.read_text().split("\n"):
        if FENCE.match(line) or (inside and line.strip() == "```"):
            inside = not inside
        elif not inside and line.startswith("#"):
            title = line.lstrip("#").strip().lower()
            out.add(re.sub(r"[^\w\- ]", "", title).replace(" ", "-"))
    return out


@pytest.mark.parametrize("md", DOCS, ids=lambda p: str(p.relative_to(REPO)))
def test_docs_links_resolve(md):
    for target in LINK.findall(md.read_text()):
        if re.match(r"^[a-z]+:", target):
            continue
        path, _, frag = target.partition("#")
        dest = (md.parent / path).resolve() if path else md
        assert dest.exists(), "%s links to %s, which is not there" % (md.name, target)
        if frag:
            assert frag in anchors(dest), "%s links to #%s, not a heading of %s" % (
                md.name, frag, dest.name)
