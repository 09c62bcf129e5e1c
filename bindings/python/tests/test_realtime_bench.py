"""tools/realtime_bench.py over real `httrack` runs: both tables, written
between their markers, with the poses compared to the baseline's."""

import os
import stat
import subprocess
import sys

import pytest

from conftest import REPO

SCRIPT = REPO / "tools" / "realtime_bench.py"
pytestmark = pytest.mark.skipif(not SCRIPT.exists(), reason="tools/realtime_bench.py not here")


@pytest.fixture(scope="module")
def seq(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("rt") / "seq"
    # bench cost reads frame 50
    subprocess.run([cli, "synth", "-q", "-o", str(d), "--frames", "51"], check=True)
    return d


def run(args):
    return subprocess.run([sys.executable, str(SCRIPT)] + args, capture_output=True, text=True)


def test_both_tables_go_between_their_markers(cli, seq, tmp_path):
    doc = tmp_path / "doc.md"
    doc.write_text("a\n<!-- scoring-table -->\nold\n<!-- /scoring-table -->\nb\n"
                   "<!-- track-ab-table -->\nold\n<!-- /track-ab-table -->\nc\n")
    r = run([cli, "--httrack", cli, "--seq", str(seq), "--frames", "2", "--rounds", "2",
             "--batches", "1,6", "--runs", "1", "--doc", str(doc)])
    assert r.returncode == 0, r.stderr
    text = doc.read_text()
    assert "old" not in text and text.startswith("a\n") and text.endswith("c\n")
    rows = [l for l in text.splitlines() if l.startswith("| random |") or
            l.startswith("| finger step |")]
    assert len(rows) == 4  # two kinds of candidates, batches 1 and 6
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 9
        assert cells[1] in ("1", "6")
        for c in cells[3:6]:  # median (min-max), microseconds
            med, rng = c.split(" ", 1)
            lo, hi = rng.strip("()").split("-")
            assert 0 < float(lo) <= float(med) <= float(hi)
        # the two paths give the same costs to float rounding
        assert float(cells[8]) < 1e-4
    # one pose is scored whole; a finger step of six poses differs from its
    # reference in one finger a pose, and is scored as differences
    kinds = {(c[0], c[1]): c[2] for c in
             ([x.strip() for x in r.strip("|").split("|")] for r in rows)}
    assert kinds[("random", "1")] == "whole" and kinds[("finger step", "1")] == "whole"
    assert kinds[("random", "6")] == "whole"
    assert kinds[("finger step", "6")] == "as differences"
    # the same binary as its own baseline: the same poses, on the paper
    # sequence and on its 640x480 twin
    assert text.count("poses byte for byte the baseline's") == 2
    assert "2 alternating runs of each" in text
    track = [[c.strip() for c in l.strip("|").split("|")] for l in text.splitlines()
             if l.startswith("| paper sequence |") or l.startswith("| 640x480 (kinect1) |")]
    assert [(r[0], r[1]) for r in track] == [
        ("paper sequence", "baseline"), ("paper sequence", "now"),
        ("640x480 (kinect1)", "baseline"), ("640x480 (kinect1)", "now")]
    for r in track:
        med = float(r[2].split(" ")[0])
        assert abs(float(r[3]) - 1.0 / med) <= 0.051 * (1.0 / med) + 0.05  # frames a second
        assert int(r[4]) > 0


def test_a_baseline_that_tracks_otherwise_is_told(cli, seq, tmp_path):
    # a "baseline" that stops after one round of palm and finger steps
    wrapper = tmp_path / "baseline.sh"
    wrapper.write_text('#!/bin/sh\nexec "%s" "$@" --alternations 1\n' % cli)
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR)
    r = run([str(wrapper), "--httrack", cli, "--seq", str(seq), "--frames", "3",
             "--rounds", "1", "--batches", "1", "--runs", "1"])
    assert r.returncode == 0, r.stderr
    assert "poses differ: keypoints" in r.stdout and "mm mean (baseline" in r.stdout


def test_bad_arguments_are_refused(cli, seq, tmp_path):
    r = run([str(tmp_path / "nope"), "--httrack", cli, "--seq", str(seq)])
    assert r.returncode == 2 and "is not an executable" in r.stderr
    r = run([cli, "--httrack", cli, "--seq", str(tmp_path)])
    assert r.returncode == 2 and "is not a sequence folder" in r.stderr
    r = run([cli, "--httrack", cli, "--seq", str(seq), "--batches", "1,x"])
    assert r.returncode == 2 and "--batches" in r.stderr
