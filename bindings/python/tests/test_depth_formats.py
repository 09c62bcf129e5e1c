"""Depth as sensors store it: units, NYU's RGB packing, .npy frames, camera
presets, and sequences that use them, against numpy's own conversion and
frames written by other writers (numpy's np.save, Pillow)."""

import json
import subprocess

import numpy as np
import pytest
from PIL import Image

import handtrack as ht

pytestmark = pytest.mark.skipif(not ht._ffi.has("ht_depth_read"),
                                reason="library has no ht_depth_read")


def want_mm(values, scale):
    """numpy's conversion: v * scale to the nearest mm, ties to even (as
    np.rint), no data for v <= 0 or not finite, 65535 at most."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.isfinite(v) & (v > 0)
    mm = np.where(ok, np.rint(np.where(ok, v, 0) * scale), 0)
    return np.minimum(mm, 65535).astype(np.uint16)


@pytest.mark.parametrize("dtype,scale", [(np.uint16, 1.0), (np.uint16, 0.12498664727900177),
                                         (np.float32, 1000.0), (np.float64, 1000.0),
                                         (np.float32, 1.0)])
def test_npy_frames_from_np_save_match_numpys_conversion(tmp_path, rng, dtype, scale):
    if dtype == np.uint16:
        v = rng.integers(0, 65536, size=(31, 47)).astype(np.uint16)
    else:
        v = rng.uniform(-0.2, 1.6 if scale > 1 else 3000.0, size=(31, 47)).astype(dtype)
        v[0, :4] = [np.nan, np.inf, -np.inf, 0]
    np.save(tmp_path / "f.npy", v)
    fmt = ht.DepthFormat(scale_mm=scale)
    assert ht.depth_size(tmp_path / "f.npy", fmt) == (47, 31)
    got = ht.read_depth(tmp_path / "f.npy", depth_format=fmt)
    np.testing.assert_array_equal(got, want_mm(v, scale))


def test_npy_that_is_not_a_depth_frame_is_refused(tmp_path):
    for bad, needle in ((np.zeros((4, 5), np.int32), "uint16, float32 or float64"),
                        (np.zeros((4, 5, 3), np.uint16), "2-D"),
                        (np.asfortranarray(np.zeros((4, 5), np.uint16)), "Fortran"),
                        (np.zeros((4, 5), ">u2"), "little-endian")):
        np.save(tmp_path / "b.npy", bad)
        with pytest.raises(ht.HandtrackError) as ei:
            ht.read_depth(tmp_path / "b.npy")
        assert ei.value.name == "HT_ERR_FORMAT" and needle in ei.value.message


def test_nyu_rgb_png_from_pillow_unpacks_256_g_plus_b(tmp_path, rng):
    rgb = rng.integers(0, 256, size=(24, 33, 3), dtype=np.uint8)
    Image.fromarray(rgb, "RGB").save(tmp_path / "nyu.png")
    fmt = ht.DepthFormat("nyu_rgb")
    got = ht.read_depth(tmp_path / "nyu.png", depth_format=fmt)
    np.testing.assert_array_equal(got, rgb[..., 1].astype(np.uint16) * 256 + rgb[..., 2])
    with pytest.raises(ht.HandtrackError) as ei:
        ht.read_depth(tmp_path / "nyu.png")
    assert ei.value.name == "HT_ERR_FORMAT" and "nyu_rgb" in ei.value.message


def test_gray16_png_in_sensor_units(tmp_path, rng):
    units = rng.integers(0, 65536, size=(20, 30)).astype(np.uint16)
    ht.write_depth_png(tmp_path / "u.png", units)
    for scale in (1.0, 0.125, 0.12498664727900177, 3.0):
        got = ht.read_depth(tmp_path / "u.png", depth_format=ht.DepthFormat(scale_mm=scale))
        np.testing.assert_array_equal(got, want_mm(units, scale))


def test_presets_and_their_numbers():
    assert ht.CAMERA_PRESETS == ("kinect1", "sr300", "sr305", "qvga", "paper")
    cam, fmt = ht.camera_preset("sr305")
    assert (cam.width, cam.height, cam.fx, cam.cx, cam.cy) == (640, 480, 476.0068054199219,
                                                               313.6830139, 242.7547302)
    assert fmt == ht.DepthFormat("gray16", 0.12498664727900177, 200.0, 1500.0)
    cam, fmt = ht.camera_preset("kinect1")
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (588.03, 587.07, 320.0, 240.0)
    assert fmt.encoding == "nyu_rgb"
    assert ht.camera_preset("paper")[0] == ht.Camera.default()
    with pytest.raises(ht.HandtrackError) as ei:
        ht.camera_preset("d415")
    assert ei.value.name == "HT_ERR_INVALID_ARG" and "sr305" in ei.value.message


def write_seq(folder, frames, ext, camera_json):
    (folder / "depth").mkdir(parents=True)
    (folder / "camera.json").write_text(json.dumps(camera_json))
    for i, f in enumerate(frames):
        if ext == "npy":
            np.save(folder / "depth" / ("%06d.npy" % i), f)
        else:
            ht.write_depth_png(folder / "depth" / ("%06d.png" % i), f)


def test_sequence_reads_camera_json_depth_keys_and_npy_frames(tmp_path, rng):
    cam = {"width": 16, "height": 12, "fx": 20, "fy": 20, "cx": 8, "cy": 6,
           "depth_scale_mm": 0.125, "depth_min_mm": 200, "depth_max_mm": 1500}
    frames = [rng.integers(0, 12000, size=(12, 16)).astype(np.uint16) for _ in range(3)]
    write_seq(tmp_path / "s", frames, "npy", cam)
    seq = ht.Sequence(tmp_path / "s")
    assert len(seq) == 3 and seq.frame_names[0] == "000000.npy"
    assert seq.depth_format == ht.DepthFormat("gray16", 0.125, 200.0, 1500.0)
    for i in range(3):
        np.testing.assert_array_equal(seq[i], want_mm(frames[i], 0.125))
    # both a .png and a .npy for one frame is refused
    ht.write_depth_png(tmp_path / "s" / "depth" / "000001.png", frames[1])
    with pytest.raises(ValueError, match="both"):
        ht.Sequence(tmp_path / "s")
    # a preset needs no camera.json
    (tmp_path / "p" / "depth").mkdir(parents=True)
    ht.write_depth_png(tmp_path / "p" / "depth" / "000000.png",
                       np.full((480, 640), 4000, np.uint16))
    seq = ht.Sequence(tmp_path / "p", camera="sr305")
    assert seq.camera.width == 640 and int(seq[0][0, 0]) == 500


@pytest.fixture()
def raw_seq(tmp_path):
    """A tiny sequence in RealSense raw units (8 a mm), camera.json saying so."""
    cam = ht.Camera.default()
    with ht.Tracker(cam, backend="c") as t:
        mm = t.render_depth(ht.Pose(palm_tz=480.0))[0]
    units = (mm.astype(np.uint32) * 8).clip(0, 65535).astype(np.uint16)
    d = {"width": 320, "height": 240, "fx": 285, "fy": 285, "cx": 160, "cy": 120,
         "depth_scale_mm": 0.125}
    write_seq(tmp_path / "raw", [units, units], "png", d)
    ht.write_poses_csv(tmp_path / "raw" / "poses.csv", [ht.Pose(palm_tz=480.0)] * 2)
    return tmp_path / "raw", mm


def test_cli_tracks_frames_in_sensor_units(cli, raw_seq, tmp_path):
    seq, mm = raw_seq
    assert ht.Sequence(seq)[0].max() == mm.max()
    fast = ["--alternations", "1", "--max-evals-palm", "60", "--max-evals-fingers", "120"]
    r = subprocess.run([cli, "track", str(seq), "-o", str(tmp_path / "out"), "-q"] + fast,
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    st = (tmp_path / "out" / "stats.csv").read_text().splitlines()[1].split(",")
    assert st[1] == "HT_OK" and int(st[2]) == np.count_nonzero(mm)
    # read as mm, the hand is 8x farther: out of the default 2000 mm range
    r = subprocess.run([cli, "track", str(seq), "-o", str(tmp_path / "out2"), "-q",
                        "--depth-scale", "1"] + fast, capture_output=True, text=True)
    assert "HT_ERR_NO_HAND" in (tmp_path / "out2" / "stats.csv").read_text()


@pytest.mark.parametrize("args,needle", [
    (["--camera", "d415"], "unknown --camera"),
    (["--depth-scale", "0"], "--depth-scale"),
    (["--depth-scale", "nan"], "--depth-scale"),
    (["--depth-format", "rgb"], "--depth-format"),
    (["--segment", "yes"], "--segment"),
])
def test_cli_depth_options_misuse_exits_2(cli, raw_seq, tmp_path, args, needle):
    seq, _ = raw_seq
    r = subprocess.run([cli, "track", str(seq), "-o", str(tmp_path / "o")] + args,
                       capture_output=True, text=True)
    assert r.returncode == 2 and needle in r.stderr


def test_cli_camera_that_does_not_fit_the_frames_is_one_error(cli, raw_seq, tmp_path):
    seq, _ = raw_seq
    r = subprocess.run([cli, "track", str(seq), "-o", str(tmp_path / "o"), "--camera", "sr305"],
                       capture_output=True, text=True)
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and "320x240, the camera says 640x480" in r.stderr
    assert not (tmp_path / "o").exists()


def test_cli_tracks_without_a_start_pose(cli, tmp_path):
    """No --init and no poses.csv: the first frame gives the start pose
    (ht_initialize()), and --segment auto turns the whole-frame
    segmentation on."""
    cam = ht.Camera.default()
    truth = [ht.Pose(palm_tz=480.0 + 3 * i, palm_tx=2.0 * i, index_mcp_abd=0.15,
                     little_mcp_abd=-0.3, thumb_cmc_abd=0.3) for i in range(3)]
    with ht.Tracker(cam, backend="c") as t:
        depths = t.render_depth(truth)
        kp_truth = np.stack([t.keypoints(p) for p in truth])
    # a wall far behind, in range: segmentation leaves it out
    depths = np.where(depths > 0, depths, 1500).astype(np.uint16)
    seq = ht.Sequence.write(tmp_path / "s", cam, depths)
    r = subprocess.run([cli, "track", seq.folder, "-o", str(tmp_path / "out"), "-q"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "frame 0: start pose found from the frame alone" in r.stderr
    kp = ht.read_keypoints_csv(tmp_path / "out" / "keypoints.csv")
    err = np.linalg.norm(kp - kp_truth, axis=2)
    print("keypoint error per frame (mm): max", np.round(err.max(axis=1), 2))
    assert np.all(err.max(axis=1) < 5.0)
    # a frame with nothing in range first: the start comes from the next one
    empty = np.zeros_like(depths[:1])
    seq2 = ht.Sequence.write(tmp_path / "s2", cam, np.concatenate([empty, depths]))
    r = subprocess.run([cli, "track", seq2.folder, "-o", str(tmp_path / "out2"), "-q"],
                       capture_output=True, text=True)
    assert "frame 1: start pose found" in r.stderr and "1 without hand" in r.stdout
    kp = ht.read_keypoints_csv(tmp_path / "out2" / "keypoints.csv")
    assert np.linalg.norm(kp[1] - kp_truth[0], axis=1).max() < 5.0


def hand_with_forearm(t, pose):
    """pose's depth with a forearm drawn down from the wrist to the image's
    bottom edge (52 mm wide, leaving the camera 0.4 mm a row) and a wall at
    1500 mm behind: (frame, the hand and forearm's pixels)."""
    cam = t.camera
    d = t.render_depth([pose])[0].astype(np.float64)
    w = t.keypoints(pose)[0]
    u0, v0 = cam.fx * w[0] / w[2] + cam.cx, cam.fy * w[1] / w[2] + cam.cy
    half = 26.0 * cam.fx / w[2]
    vv, uu = np.mgrid[0:cam.height, 0:cam.width]
    arm = (np.abs(uu - u0) <= half) & (vv >= v0 - 3)
    z0 = d[int(round(v0)) - 3, int(round(u0))] or w[2] - 10
    za = z0 + 0.4 * np.maximum(0, vv - v0)
    d = np.where(arm & ((d == 0) | (d > za)), za, d)
    body = d > 0
    return np.where(body, d, 1500).round().astype(np.uint16), body


def test_segment_frame_tracks_the_segmented_hand_and_counts_the_forearm(cli, tmp_path):
    """segment_hand()'s forearm_pixels is exactly the hand-and-forearm blob's
    pixels it did not keep; Tracker(segment_frame=True) on the whole frame
    gives the pose that the default tracker gives on segment_hand()'s hand;
    `httrack track --segment on` gives it too."""
    cam = ht.Camera.default()
    truth = ht.Pose(palm_tz=470.0, palm_rz=0.2, index_mcp_flex=0.5, ring_pip_flex=0.7)
    with ht.Tracker(cam) as t:
        frame, body = hand_with_forearm(t, truth)
        hand, info = ht.segment_hand(cam, frame)
        kept = hand > 0
        assert not np.any(kept & ~body)
        assert info["forearm_pixels"] == int(body.sum() - kept.sum()) > 1000
        assert info["pixels"] == int(kept.sum())
        want, st_want = t.track(hand, truth)
        _, st_whole = t.track(frame, truth)
    with ht.Tracker(cam, segment_frame=True) as ts:
        assert ts.options["segment_frame"] is True
        got, st = ts.track(frame, truth)
    np.testing.assert_array_equal(np.array(got), np.array(want))
    assert st["observed_points"] == st_want["observed_points"]
    assert st_whole["observed_points"] > st["observed_points"]  # the forearm leaks in
    with pytest.raises(TypeError):
        ht.Tracker(cam, segment_fram=True)
    seq = ht.Sequence.write(tmp_path / "s", cam, frame[None])
    ht.write_poses_csv(tmp_path / "init.csv", [truth])
    r = subprocess.run([cli, "track", seq.folder, "-o", str(tmp_path / "out"), "-q", "--init",
                        str(tmp_path / "init.csv"), "--segment", "on"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    np.testing.assert_allclose(ht.read_poses_csv(tmp_path / "out" / "poses.csv")[0],
                               np.array(want), atol=1e-6)


def test_synth_with_a_camera_preset_draws_its_image_size_in_mm(cli, tmp_path):
    # httrack synth --camera: the preset's intrinsics and size, depth in mm;
    # the hand is where the preset's camera sees it (its centre pixel's depth
    # near the palm's distance)
    d = tmp_path / "s"
    subprocess.run([cli, "synth", "-q", "-o", str(d), "--frames", "2", "--camera", "kinect1"],
                   check=True)
    cam = json.loads((d / "camera.json").read_text())
    want = ht.camera_preset("kinect1")[0]
    assert (cam["width"], cam["height"]) == (640, 480)
    assert (cam["fx"], cam["fy"], cam["cx"], cam["cy"]) == (want.fx, want.fy, want.cx, want.cy)
    z = np.asarray(Image.open(d / "depth" / "000000.png"), dtype=np.float64)
    assert z.shape == (480, 640)
    hand = z[z > 0]
    assert hand.size > 8000  # about 4x the 320x240 frame's pixels
    assert 500 < np.median(hand) < 700
    r = subprocess.run([cli, "synth", "-q", "-o", str(tmp_path / "t"), "--camera", "nope"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "unknown --camera 'nope'" in r.stderr
