"""Tracking from Python against the CLI and against the ground truth."""

import os
import subprocess
import sys

import numpy as np
import pytest

import handtrack as ht

from conftest import FAST


def cli_flags(options):
    names = {"alternations": "--alternations", "max_evals_palm": "--max-evals-palm",
             "max_evals_fingers": "--max-evals-fingers", "backend": "--backend", "cost": "--cost"}
    out = []
    for k, v in options.items():
        out += [names[k], str(v)]
    return out


@pytest.fixture(scope="module")
def synth(cli, tmp_path_factory):
    seq = tmp_path_factory.mktemp("synth") / "seq"
    subprocess.run([cli, "synth", "-n", "4", "-o", str(seq), "-q"], check=True,
                   capture_output=True)
    return ht.Sequence(seq)


# The baselines d1/d2 run in C on every backend, so d2 is run once.
@pytest.mark.parametrize("backend,cost", [("c", "f"), ("auto", "f"), ("c", "fd"), ("auto", "fd"),
                                          ("c", "d2")])
def test_tracking_from_python_gives_the_clis_poses(cli, synth, tmp_path, backend, cost):
    opts = dict(FAST, backend=backend, cost=cost)
    out = tmp_path / "cli"
    subprocess.run([cli, "track", synth.folder, "-o", str(out), "-q"] + cli_flags(opts),
                   check=True, capture_output=True)
    with ht.Tracker(synth.camera, **opts) as t:
        poses, kps, stats = t.track_sequence(synth)
    assert [s["status"] for s in stats] == ["HT_OK"] * len(synth)
    np.testing.assert_array_equal(poses, ht.read_poses_csv(out / "poses.csv"))
    np.testing.assert_array_equal(kps, ht.read_keypoints_csv(out / "keypoints.csv"))
    # it tracked something: the start was the ground truth's first pose
    np.testing.assert_array_equal(t.pose.as_array(), poses[-1])
    assert not np.array_equal(poses[1], poses[0])


def test_tracking_a_rendered_sequence_stays_near_the_ground_truth(camera, tmp_path):
    """The palm moves by 3, -2, 2 mm a frame; the default tracker follows it
    to within a few mm at every keypoint."""
    truth = [ht.Pose(palm_tx=3.0 * i, palm_ty=-2.0 * i, palm_tz=450.0 + 2.0 * i,
                     index_pip_flex=0.3) for i in range(5)]
    with ht.Tracker(camera, backend="c") as t:
        depths = t.render_depth(truth)
        kp_truth = np.stack([t.keypoints(p) for p in truth])
        seq = ht.Sequence.write(tmp_path / "seq", camera, depths, truth, kp_truth)
        poses, kps, stats = t.track_sequence(seq)
    err = np.linalg.norm(kps - kp_truth, axis=2)
    print("keypoint error per frame (mm): max", np.round(err.max(axis=1), 2),
          "mean", np.round(err.mean(axis=1), 2))
    assert np.all(err.max(axis=1) < 2.5)
    assert all(s["observed_points"] == np.count_nonzero(d) for s, d in zip(stats, depths))


def test_track_updates_the_pose_and_reports_stats(camera):
    with ht.Tracker(camera, backend="c", **FAST) as t:
        start = ht.Pose()
        depth = t.render_depth(ht.Pose(palm_tx=3.0))[0]
        pose, stats = t.track(depth, start)
        assert isinstance(pose, ht.Pose) and pose == t.pose
        assert abs(pose.palm_tx - 3.0) < 1.0
        assert stats["evaluations_palm"] >= 7 and stats["evaluations_fingers"] >= 21
        assert stats["observed_points"] == np.count_nonzero(depth)
        assert set(stats) >= {"cost", "batches", "time_total_s"}


def test_a_large_hand_is_scored_on_every_other_pixel():
    """score_pixels (default 2500): the same hand at 600 mm fills about
    12000 pixels of a 640x480 frame and is scored on every other pixel
    (stats' pixel_step 2, as httrack track's stats.csv reports it); with
    0, on every pixel. Both poses land on the truth and differ."""
    camera = ht.Camera(640, 480, 588.0, 588.0, 320.0, 240.0)
    truth = ht.Pose(palm_tz=600.0, palm_rx=0.15, index_pip_flex=0.3)
    start = ht.Pose(palm_tx=2.0, palm_tz=600.0, palm_rx=0.15, index_pip_flex=0.4)
    poses = []
    for score_pixels, step in ((None, 2), (0, 1)):
        opts = dict(FAST) if score_pixels is None else dict(FAST, score_pixels=score_pixels)
        with ht.Tracker(camera, **opts) as t:
            assert ht.default_options()["score_pixels"] == 2500
            depth = t.render_depth(truth)[0]
            pose, stats = t.track(depth, start)
            assert 10000 <= stats["observed_points"] < 22500
            assert stats["pixel_step"] == step
            err = np.linalg.norm(t.keypoints(pose) - t.keypoints(truth), axis=1).max()
            print("score_pixels %s: step %d, largest keypoint error %.2f mm"
                  % (score_pixels, stats["pixel_step"], err))
            assert err < 3.0
            poses.append(pose.as_array())
    assert not np.array_equal(poses[0], poses[1])
    with pytest.raises(ht.HandtrackError, match="score_pixels"):
        ht.Tracker(camera, score_pixels=-1)


def track_one_frame(camera, **options):
    """Tracks one rendered frame (the middle PIP at 0.4 rad) from a start 2 mm
    and 0.1 rad off with these tracker options; returns (the evaluations of
    its steps, the largest keypoint error in mm)."""
    truth = ht.Pose(palm_tz=560.0, palm_rx=0.15, middle_pip_flex=0.4)
    start = ht.Pose(palm_tx=2.0, palm_tz=560.0, palm_rx=0.15, middle_pip_flex=0.5)
    with ht.Tracker(camera, **options) as t:
        for k, v in options.items():
            assert t.options[k] == v
        pose, stats = t.track(t.render_depth(truth)[0], start)
        err = np.linalg.norm(t.keypoints(pose) - t.keypoints(truth), axis=1).max()
    evals = stats["evaluations_palm"] + stats["evaluations_fingers"]
    print("%s: %d evaluations, largest keypoint error %.2f mm" % (options, evals, err))
    return evals, err


def test_a_quicker_contraction_evaluates_fewer_poses(camera):
    """contraction (default 0.5, Torczon's): at 0.25 each step reaches its
    size tolerance in half the contractions, so a frame's steps evaluate
    fewer poses, and the pose still lands on the truth."""
    assert ht.default_options()["contraction"] == 0.5
    evals = {}
    for contraction in (0.5, 0.25):
        evals[contraction], err = track_one_frame(camera, contraction=contraction)
        assert err < 3.0
    assert evals[0.25] < 0.9 * evals[0.5]
    with pytest.raises(ht.HandtrackError, match="contraction"):
        ht.Tracker(camera, contraction=1.0)


def test_reused_points_lower_the_evaluations(camera):
    """reuse_points (default on): a step scores no pose again that it scored
    among its last 4 (n + 1); off, every candidate is scored. Both land on
    the truth."""
    assert ht.default_options()["reuse_points"] is True
    evals = {}
    for reuse in (True, False):
        evals[reuse], err = track_one_frame(camera, reuse_points=reuse)
        assert err < 3.0
    assert evals[True] < evals[False]



def test_palm_steps_start_from_the_palms_last_motion(cli, camera, tmp_path):
    """palm_step_motion (default 0: off; 4 here): from the third frame on, a frame's
    palm steps start at palm_step_motion times the palm's last
    frame-to-frame change (each of the six in its start step, the largest),
    within [0.25, 1]; stats' palm_step_scale, computed again here from the
    poses returned, and stats.csv's palm_scale column from httrack track on
    the same frames. A still palm starts at the floor and evaluates fewer
    palm poses than palm_step_motion 0, which keeps the full steps."""
    assert ht.default_options()["palm_step_motion"] == 0.0
    truth = [ht.Pose(palm_tz=450.0, index_pip_flex=0.2 + 0.05 * i, middle_pip_flex=0.1 * i)
             for i in range(5)]
    scales, palm_evals = {}, {}
    for motion in (4.0, 0.0):
        with ht.Tracker(camera, backend="c", palm_step_motion=motion, **FAST) as t:
            depths = t.render_depth(truth)
            seq = ht.Sequence.write(tmp_path / ("seq%g" % motion), camera, depths, truth,
                                    np.stack([t.keypoints(p) for p in truth]))
            poses, _, stats = t.track_sequence(seq)
        steps = np.array([8.0] * 3 + [0.08] * 3)
        want = [1.0, 1.0]
        for i in range(2, len(truth)):
            m = np.max(np.abs(poses[i - 1][:6] - poses[i - 2][:6]) / steps)
            want.append(min(max(motion * m, 0.25), 1.0) if motion > 0 else 1.0)
        scales[motion] = [s["palm_step_scale"] for s in stats]
        print("palm_step_motion %g: scales %s" % (motion, np.round(scales[motion], 3)))
        np.testing.assert_allclose(scales[motion], want, rtol=0, atol=1e-12)
        palm_evals[motion] = sum(s["evaluations_palm"] for s in stats[2:])
    assert min(scales[4.0][2:]) < 1.0
    assert palm_evals[4.0] < palm_evals[0.0]
    out = tmp_path / "cli"
    subprocess.run([cli, "track", str(tmp_path / "seq4"), "-o", str(out), "-q", "--backend", "c",
                    "--palm-step-motion", "4"] + cli_flags(FAST), check=True,
                   capture_output=True)
    rows = np.genfromtxt(out / "stats.csv", delimiter=",", names=True, dtype=None,
                         encoding="ascii")
    np.testing.assert_allclose(rows["palm_scale"], scales[4.0], rtol=1e-3)
    with pytest.raises(ht.HandtrackError, match="palm_step_motion"):
        ht.Tracker(camera, palm_step_motion=-1.0)

def test_a_frame_without_hand_raises_and_keeps_the_pose(camera):
    with ht.Tracker(camera, backend="c", **FAST) as t:
        t.pose = ht.Pose(palm_tx=7.0)
        with pytest.raises(ht.NoHandError) as ei:
            t.track(np.zeros(camera.shape, np.uint16))
        assert ei.value.name == "HT_ERR_NO_HAND"
        assert t.pose.palm_tx == 7.0


def test_track_sequence_warns_on_a_broken_frame_or_raises_with_strict(camera, tmp_path):
    truth = [ht.Pose(palm_tx=2.0 * i) for i in range(3)]
    with ht.Tracker(camera, backend="c", **FAST) as t:
        depths = t.render_depth(truth)
        seq = ht.Sequence.write(tmp_path / "seq", camera, depths, truth)
        (tmp_path / "seq" / "depth" / "000001.png").write_bytes(b"not a png")
        with pytest.warns(RuntimeWarning, match="frame 1 skipped: .*000001.png"):
            poses, _, stats = t.track_sequence(seq)
        assert [s["status"] for s in stats] == ["HT_OK", "HT_ERR_FORMAT", "HT_OK"]
        assert np.array_equal(poses[1], poses[0])
        with pytest.raises(ht.HandtrackError, match="000001.png"):
            t.track_sequence(seq, init=truth[0], strict=True)


def test_an_error_message_names_its_function_once(camera):
    with ht.Tracker(camera, backend="c") as t:
        bad = ht.Pose(palm_tz=float("nan"))
        with pytest.raises(ht.HandtrackError) as e:
            t.track(np.zeros((camera.height, camera.width), np.uint16), bad)
    text = str(e.value)
    assert text.startswith("ht_track_frame: HT_ERR_INVALID_ARG: ")
    assert text.count("ht_track_frame") == 1, text


def test_the_opencl_renderer_tracks_as_the_osmesa_one(synth):
    """renderer="opencl" (kernels/render.cl) ray-casts the same quadrics as
    OSMesa's shaders: the same frames tracked with each stay as near the
    ground truth, and the poses agree closely (not bit for bit: the depths
    differ in the last float bits)."""
    out = {}
    gl = "osmesa" if "osmesa" in ht.renderers_built() else "egl"
    for r in (gl, "opencl"):
        with ht.Tracker(synth.camera, renderer=r) as t:  # the default budgets
            assert t.options["renderer"] == r
            out[r] = t.track_sequence(synth)
        assert [s["status"] for s in out[r][2]] == ["HT_OK"] * len(synth)
    err = {r: np.linalg.norm(kps - synth.keypoints, axis=2).mean(axis=1)
           for r, (poses, kps, _) in out.items()}
    d = np.linalg.norm(out["opencl"][1] - out[gl][1], axis=2).mean(axis=1)
    print("keypoint error per frame (mm):", {r: np.round(e, 3) for r, e in err.items()},
          "difference between the renderers:", np.round(d, 3))
    for r, e in err.items():  # the paper table's "no frame over 5 mm"
        assert np.all(e < 5.0), r
    assert err["opencl"].mean() < err[gl].mean() + 0.5
    assert np.all(d < 2.0)
    with pytest.raises(ValueError, match="renderer must be one of"):
        ht.Tracker(synth.camera, renderer="vulkan")


def test_the_egl_renderer_tracks_as_the_osmesa_one_bit_for_bit(synth):
    """renderer="egl" runs OSMesa's shaders on a headless EGL context, on
    the same Mesa: the same depth bits, so the same poses, bit for bit."""
    built = ht.renderers_built()
    if "osmesa" not in built or "egl" not in built:
        pytest.skip("this libhandtrack has %s only: nothing to compare" % built)
    out = {}
    for r in ("osmesa", "egl"):
        with ht.Tracker(synth.camera, renderer=r, backend="c") as t:
            assert t.renderer == r
            out[r] = t.track_sequence(synth, frames=3)
        assert [s["status"] for s in out[r][2]] == ["HT_OK"] * 3
    np.testing.assert_array_equal(out["osmesa"][0], out["egl"][0])
    np.testing.assert_array_equal(out["osmesa"][1], out["egl"][1])


def test_a_renderer_not_built_is_a_clear_error(synth):
    """A renderer this library was built without: HandtrackError naming it
    (HT_ERR_UNSUPPORTED in ht_tracker_last_error())."""
    missing = [r for r in ("osmesa", "egl") if r not in ht.renderers_built()]
    if not missing:
        pytest.skip("both GL renderers are built")
    for r in missing:
        with ht.Tracker(synth.camera, renderer=r) as t:
            with pytest.raises(ht.HandtrackError, match="built without"):
                t.renderer


def test_the_default_renderer_follows_the_backend(synth):
    """renderer="auto" (the default) is the OpenCL ray caster when the
    compute backend is OpenCL and OSMesa (else EGL) with the plain-C
    backend; the renderer named explicitly is the one used."""
    assert ht.default_options()["renderer"] == "auto"
    gl = "osmesa" if "osmesa" in ht.renderers_built() else "egl"
    assert "opencl" in ht.renderers_built()
    with ht.Tracker(synth.camera) as t:
        assert t.device.startswith("OpenCL:")
        assert t.renderer == "opencl"
        assert t.renderer_note == ""
    with ht.Tracker(synth.camera, backend="c") as t:
        assert t.renderer == gl
        assert t.renderer_note == ("the OpenCL ray caster needs an OpenCL compute backend, "
                                   "and it is C (backend chosen by options)")
    for r in ht.renderers_built():
        with ht.Tracker(synth.camera, renderer=r) as t:
            assert t.renderer == r
            assert t.renderer_note == ""


AUTO_PROBE = """
import sys, handtrack as ht
with ht.Tracker(ht.Camera(320, 240, 285.0, 285.0, 160.0, 120.0)) as t:
    print(t.device)
    print(t.renderer)
    print(t.renderer_note)
"""


def test_auto_says_why_it_did_not_get_the_ray_caster(cli, synth, tmp_path):
    """The ray caster's program broken on PoCL (POCL_EXTRA_BUILD_FLAGS
    redefines the block height that only kernels/render.cl reads): the
    volume and the costs still build, renderer="auto" falls back to a GL
    renderer, renderer_note gives the build error, and httrack track and
    httrack calibrate warn with it (the silent fallback is several times
    slower)."""
    env = dict(os.environ, POCL_EXTRA_BUILD_FLAGS="-DRD_BLOCK_ROWS=notanumber")
    p = subprocess.run([sys.executable, "-c", AUTO_PROBE], env=env, check=True,
                       capture_output=True, text=True)
    device, renderer, note = p.stdout.splitlines()[:3]
    if "Portable Computing Language" not in device:
        pytest.skip("the OpenCL platform is not PoCL: %s" % device)
    gl = "osmesa" if "osmesa" in ht.renderers_built() else "egl"
    assert renderer == gl, p.stdout
    assert note.startswith("the OpenCL ray caster did not open: clBuildProgram"), note
    assert "notanumber" in p.stdout, p.stdout  # the build log, on the lines after
    r = subprocess.run([cli, "track", "-q", synth.folder, "-o", str(tmp_path / "run"),
                        "--frames", "1"], env=env, check=True, capture_output=True, text=True)
    assert ("httrack track: warning: the OpenCL ray caster did not open: clBuildProgram"
            in r.stderr), r.stderr
    assert ("; rendering with %s, several times slower" % gl) in r.stderr, r.stderr
    # httrack calibrate, which evaluates many more poses, warns the same
    r = subprocess.run([cli, "calibrate", "-q", synth.folder, "-o", str(tmp_path / "s.json"),
                        "--frames", "1", "--params", "scale"], env=env, check=True,
                       capture_output=True, text=True)
    assert ("httrack calibrate: warning: the OpenCL ray caster did not open: clBuildProgram"
            in r.stderr), r.stderr
    # without the break: no warning
    r = subprocess.run([cli, "track", "-q", synth.folder, "-o", str(tmp_path / "run2"),
                        "--frames", "1"], check=True, capture_output=True, text=True)
    assert "warning" not in r.stderr, r.stderr
