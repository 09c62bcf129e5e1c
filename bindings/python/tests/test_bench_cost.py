"""tools/bench_cost.py over real `httrack bench cost` runs."""

import json
import subprocess
import sys

import pytest

from conftest import REPO

SCRIPT = REPO / "tools" / "bench_cost.py"


@pytest.mark.skipif(not SCRIPT.exists(), reason="tools/bench_cost.py not in this tree")
def test_bench_cost_reports_every_figure_with_its_spread(cli):
    out = subprocess.run([sys.executable, str(SCRIPT), "--httrack", cli, "--runs", "2",
                          "--reps", "2", "--json"],
                         check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    assert j["runs"] == 2 and j["batch"] == 60
    assert j["model_points_per_pose"] > 1000
    figs = j["figures"]
    for key in ("f_nearest_us", "f_trilinear_us", "fd_us", "fd_over_f", "fd_over_f_fresh",
                "d2_us", "d2_brute_us", "render_us",
                "d2_over_f", "d2_brute_over_f", "d2_brute_over_f_nearest", "share_cached",
                "share_fresh"):
        f = figs[key]
        assert 0 < f["min"] <= f["median"] <= f["max"], key
    # each ratio is its two times' ratio run by run, so its spread lies
    # within the bounds the times' spreads allow (no claim about which cost
    # is faster: that is the benchmark's to measure, not the test's)
    for ratio, num, den in (("d2_over_f", "d2_us", "f_trilinear_us"),
                            ("d2_brute_over_f", "d2_brute_us", "f_trilinear_us"),
                            ("d2_brute_over_f_nearest", "d2_brute_us", "f_nearest_us")):
        lo = figs[num]["min"] / figs[den]["max"]
        hi = figs[num]["max"] / figs[den]["min"]
        assert lo * (1 - 1e-9) <= figs[ratio]["min"] <= figs[ratio]["max"] <= hi * (1 + 1e-9), ratio


@pytest.mark.skipif(not SCRIPT.exists(), reason="tools/bench_cost.py not in this tree")
def test_bench_cost_names_a_missing_httrack(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), "--httrack", str(tmp_path / "nope"),
                        "--runs", "1"], capture_output=True, text=True)
    assert r.returncode != 0
    assert "bench cost failed" in r.stderr and "nope" in r.stderr
