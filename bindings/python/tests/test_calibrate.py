"""Hand-size calibration from Python and from the CLI (httrack calibrate,
httrack track --calibrate)."""

import json
import subprocess

import numpy as np
import pytest

import handtrack as ht

from conftest import FAST

pytestmark = pytest.mark.skipif(not ht._ffi.has("ht_calibrate_shape"),
                                reason="library has no ht_calibrate_shape")


def larger_hand():
    s = ht.HandShape()
    s.scale = 1.08
    return s


@pytest.fixture(scope="module")
def frames(camera):
    poses = [ht.Pose(palm_tz=470.0, index_mcp_abd=0.15, little_mcp_abd=-0.2),
             ht.Pose(palm_tz=490.0, palm_rx=0.2, middle_mcp_flex=0.6, ring_mcp_flex=0.4)]
    with ht.Tracker(camera, shape=larger_hand(), backend="c") as t:
        return t.render_depth(poses), np.array([p.as_array() for p in poses])


def test_calibrate_finds_the_scale_and_the_tracker_keeps_it(camera, frames):
    depths, poses = frames
    with ht.Tracker(camera, backend="c", **FAST) as t:
        shape, refit, stats = t.calibrate(list(depths), poses, params=("scale",), rounds=2)
        assert t.shape == shape
        # only the scale was fitted: everything else is the default hand's
        d = ht.HandShape()
        np.testing.assert_array_equal(shape.finger_radius_mm, d.finger_radius_mm)
        assert shape.palm_width_mm == d.palm_width_mm
        print("scale", shape.scale, stats)
        assert abs(shape.scale - 1.08) < 0.02
        assert stats["cost_end"] < stats["cost_start"] and stats["rounds"] == 2
        assert refit.shape == (2, 26) and np.all(np.isfinite(refit))


def test_calibrate_refuses_misuse(camera, frames):
    depths, poses = frames
    with ht.Tracker(camera, backend="c") as t:
        with pytest.raises(ValueError, match="one pose per frame"):
            t.calibrate(list(depths), poses[:1])
        with pytest.raises(ValueError, match="params"):
            t.calibrate(list(depths), poses, params=("size",))
        with pytest.raises(TypeError, match="no option"):
            t.calibrate(list(depths), poses, steps=3)
        with pytest.raises(ht.HandtrackError) as ei:
            t.calibrate(list(depths), poses, rounds=0)
        assert ei.value.name == "HT_ERR_INVALID_ARG" and "options" in ei.value.message
        with pytest.raises(ht.NoHandError):
            t.calibrate([np.zeros(camera.shape, np.uint16)], poses[:1])
        assert t.shape == ht.HandShape()


def test_shape_json_round_trips(tmp_path):
    s = larger_hand()
    s.finger_length_mm[2, 1] = 28.000000000000004
    s.write_json(tmp_path / "s.json")
    assert ht.HandShape.read_json(tmp_path / "s.json") == s
    with pytest.raises(ht.HandtrackError):
        ht.HandShape(scale=-1.0).write_json(tmp_path / "bad.json")


@pytest.fixture(scope="module")
def large_seq(cli, tmp_path_factory):
    seq = tmp_path_factory.mktemp("large") / "seq"
    # "large": the shipped shape, found by name (shapes/, build/shapes)
    subprocess.run([cli, "synth", "-q", "-n", "4", "-o", str(seq), "--shape", "large"],
                   check=True)
    return seq


def fast_flags():
    return ["--alternations", "1", "--max-evals-palm", "120", "--max-evals-fingers", "240"]


def test_cli_calibrate_writes_a_shape_that_track_reads(cli, large_seq, tmp_path):
    out = tmp_path / "shape.json"
    r = subprocess.run([cli, "calibrate", str(large_seq), "-o", str(out), "--frames", "2",
                        "--rounds", "1", "--params", "scale", "-q"] + fast_flags(),
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "calibrate: 2 frames" in r.stdout and "scale" in r.stdout
    shape = ht.HandShape.read_json(out)
    assert shape.scale > 1.0  # the sequence's hand is 5% larger
    assert json.loads(out.read_text())["palm"]["width_mm"] == 85
    run = tmp_path / "run"
    r = subprocess.run([cli, "track", str(large_seq), "-o", str(run), "--frames", "2",
                        "--shape", str(out), "-q"] + fast_flags(), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_cli_track_calibrate_writes_its_shape_and_tracks_every_frame(cli, large_seq, tmp_path):
    run = tmp_path / "run"
    r = subprocess.run([cli, "track", str(large_seq), "-o", str(run), "--calibrate", "2", "-q"]
                       + fast_flags(), capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "calibrate: 2 frames" in r.stdout and "track: 4 frames" in r.stdout
    shape = ht.HandShape.read_json(run / "shape.json")
    kp = ht.read_keypoints_csv(run / "keypoints.csv")
    poses = ht.read_poses_csv(run / "poses.csv")
    assert kp.shape == (4, 21, 3) and poses.shape == (4, 26)
    # the keypoints are the calibrated hand's, not the default one's
    np.testing.assert_allclose(kp[3], ht.keypoints(ht.Pose(poses[3]), shape), rtol=0, atol=1e-9)


@pytest.mark.parametrize("args,needle", [
    (["--params", "size"], "--params"),
    (["--rounds", "0"], "--rounds"),
    (["--max-evals", "5"], "--max-evals"),
    (["--frames", "0"], "--frames"),
    (["--cost", "nope"], "unknown --cost"),
    (["--fd-weight", "-1"], "--fd-weight"),
])
def test_cli_calibrate_misuse_exits_2(cli, large_seq, tmp_path, args, needle):
    r = subprocess.run([cli, "calibrate", str(large_seq), "-o", str(tmp_path / "s.json")] + args,
                       capture_output=True, text=True)
    assert r.returncode == 2 and needle in r.stderr
    assert not (tmp_path / "s.json").exists()


def test_cli_calibrate_without_output_or_poses_exits_2(cli, large_seq, tmp_path):
    r = subprocess.run([cli, "calibrate", str(large_seq)], capture_output=True, text=True)
    assert r.returncode == 2 and "-o" in r.stderr
    r = subprocess.run([cli, "calibrate", str(large_seq), "-o", str(tmp_path / "s.json"),
                        "--poses", str(tmp_path / "missing.csv")], capture_output=True, text=True)
    assert r.returncode == 1 and "missing.csv" in r.stderr
