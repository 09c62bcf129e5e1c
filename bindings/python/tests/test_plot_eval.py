"""tools/plot_eval.py on results with known errors."""

import subprocess
import sys

import numpy as np
import pytest

import handtrack as ht

from conftest import REPO

SCRIPT = REPO / "tools" / "plot_eval.py"


@pytest.mark.skipif(not SCRIPT.exists(), reason="tools/plot_eval.py not in this tree")
def test_plot_eval_draws_both_figures_and_measures_the_errors(tmp_path):
    n = 10
    poses = np.tile(ht.Pose().as_array(), (n, 1))
    poses[:, 16] = np.linspace(0, 1.2, n)  # middle_pip_flex
    kp = np.stack([ht.keypoints(p) for p in poses])
    ht.write_poses_csv(tmp_path / "poses.csv", poses)
    ht.write_keypoints_csv(tmp_path / "keypoints.csv", kp)
    res = tmp_path / "res"
    res.mkdir()
    off = poses.copy()
    off[:, 16] += np.radians(4.0)
    kp_off = kp.copy()
    kp_off[:5, 12, 0] += 30.0  # middle tip 30 mm off in half the frames
    ht.write_results(res, off, kp_off)
    out = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path), "%s=shifted" % res,
                          "-o", str(tmp_path / "fig4.png"), "--success",
                          str(tmp_path / "success.png")],
                         check=True, capture_output=True, text=True).stdout
    assert "shifted: 10 frames, middle_pip_flex error mean 4.00 deg, max 4.00 deg" in out
    assert "largest keypoint error mean 15.00 mm, frames under 20 mm 50%" in out
    for name in ("fig4.png", "success.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(not SCRIPT.exists(), reason="tools/plot_eval.py not in this tree")
def test_plot_eval_names_a_missing_folder_without_a_traceback(tmp_path):
    r = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "nope"), str(tmp_path),
                        "-o", str(tmp_path / "f.png")], capture_output=True, text=True)
    assert r.returncode == 1
    assert "nope has no poses.csv (no such folder)" in r.stderr
    assert "Traceback" not in r.stderr
