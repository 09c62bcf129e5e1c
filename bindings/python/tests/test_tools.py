"""The tool commands of docs/benchmarks.md run as printed: a script under
tools/ that imports handtrack finds the build tree's library without
HANDTRACK_LIBRARY (tools/tool_common.py), init_experiment.py's table has its
rows, and the scripts write their tables where the docs keep them: between
the markers of docs/benchmarks.md (--doc FILE, or --readme FILE, its old
name), none of which is left in the README."""

import os
import re
import subprocess
import sys

import pytest

from conftest import REPO

BUILD_LIB = REPO / "build" / "src" / "libhandtrack.so"
TOOLS = REPO / "tools"
BENCHMARKS = REPO / "docs" / "benchmarks.md"


def table_names():
    """The marker names the scripts write, read from their source."""
    names = set()
    for p in TOOLS.glob("*.py"):
        names |= set(re.findall(r'write_between\(a\.doc, "([a-z-]+)"', p.read_text()))
    names |= set(re.findall(r'write_between\(sys\.argv\[2\], "([a-z-]+)"',
                            (TOOLS / "paper_experiment.sh").read_text()))
    return names


def test_every_table_a_script_writes_has_its_markers_in_benchmarks_md():
    names = table_names()
    assert {"paper-table", "shape-table", "real-table", "peer-table", "segment-table",
            "init-table", "init-synth-table", "evals-table", "outputs-table"} <= names, names
    doc, readme = BENCHMARKS.read_text(), (REPO / "README.md").read_text()
    for n in names:
        m0, m1 = "<!-- %s -->" % n, "<!-- /%s -->" % n
        assert doc.count(m0) == 1 and doc.count(m1) == 1, n
        assert doc.index(m0) < doc.index(m1), n
        assert m0 not in readme and m1 not in readme, n


def run_py(code):
    return subprocess.run([sys.executable, "-c", code], cwd=TOOLS, capture_output=True,
                          text=True, timeout=60)


def test_doc_option_and_its_old_name():
    r = run_py("import argparse, tool_common as t\n"
               "ap = argparse.ArgumentParser(); t.add_doc_option(ap)\n"
               "print(ap.parse_args(['--doc', 'a.md']).doc, ap.parse_args(['--readme', 'b.md']).doc,"
               " ap.parse_args([]).doc)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["a.md", "b.md", "None"]


def test_write_between_names_a_file_without_the_markers(tmp_path):
    f = tmp_path / "doc.md"
    f.write_text("before\n<!-- t -->\nold\n<!-- /t -->\nafter\n")
    r = run_py("import tool_common as t; t.write_between(%r, 't', 'new')" % str(f))
    assert r.returncode == 0, r.stderr
    assert f.read_text() == "before\n<!-- t -->\nnew\n<!-- /t -->\nafter\n"
    r = run_py("import tool_common as t; t.write_between(%r, 'u', 'new')" % str(f))
    assert r.returncode != 0 and str(f) in r.stderr and "<!-- u -->" in r.stderr
    assert f.read_text() == "before\n<!-- t -->\nnew\n<!-- /t -->\nafter\n"


@pytest.mark.skipif(not BUILD_LIB.exists(), reason="no build/src/libhandtrack.so in this tree")
def test_a_tool_script_finds_the_build_trees_library(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HANDTRACK_LIBRARY"}
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- init-synth-table -->\nold\n<!-- /init-synth-table -->\ny\n")
    r = subprocess.run([sys.executable, str(TOOLS / "init_experiment.py"), "--frames",
                        "1", "--seed", "3", "--readme", str(doc)], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| 3 |")]
    assert len(rows) == 2 and rows[-1].startswith("| 3 | 0..60 deg | 1 |"), r.stdout
    assert "Renderer: " in r.stdout
    text = doc.read_text()
    assert "old" not in text and rows[-1] in text and text.startswith("x\n<!-- init-synth")


@pytest.mark.skipif(not BUILD_LIB.exists(), reason="no build/src/libhandtrack.so in this tree")
def test_bench_outputs_measures_every_row_and_writes_its_table(cli, tmp_path):
    pytest.importorskip("rerun")
    pytest.importorskip("dask.distributed")
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- outputs-table -->\nold\n<!-- /outputs-table -->\ny\n")
    r = subprocess.run([sys.executable, str(TOOLS / "bench_outputs.py"), "--frames", "3",
                        "--sequences", "2", "--seq-frames", "2", "--reps", "1", "--out",
                        str(tmp_path / "out"), "--httrack", cli, "--doc", str(doc)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| ") and
            not line.startswith("| what")]
    assert len(rows) == 7, r.stdout
    assert [row.split(" | ")[1] for row in rows] == ["3"] * 4 + ["4"] * 3
    assert all(row.split(" | ")[-1].strip(" |").endswith("KB") for row in rows[1:4])
    assert sum("poses identical" in row for row in rows) == 2
    text = doc.read_text()
    assert "old" not in text and rows[-1] in text
