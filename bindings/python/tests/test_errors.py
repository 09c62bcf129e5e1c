"""Bad arrays, bad options and a closed tracker give the documented errors."""

import gc

import numpy as np
import pytest

import handtrack as ht


def test_depth_arrays_are_checked(tracker, camera):
    good = np.zeros(camera.shape, np.uint16)
    with pytest.raises(ValueError, match="dtype uint16"):
        tracker.track(good.astype(np.float32))
    with pytest.raises(ValueError, match=r"\(240, 320\)"):
        tracker.track(np.zeros((320, 240), np.uint16))
    with pytest.raises(ValueError, match=r"\(240, 320\)"):
        tracker.track(np.zeros((2, 240, 320), np.uint16))
    with pytest.raises(ValueError, match="C-contiguous"):
        tracker.track(np.asfortranarray(good))
    with pytest.raises(ValueError, match="C-contiguous"):
        tracker.track(np.zeros((240, 640), np.uint16)[:, ::2])
    with pytest.raises(ValueError, match="numpy uint16 array"):
        tracker.track(good.tolist())
    with pytest.raises(ValueError, match="observed_depth_mm"):
        tracker.costs(good[:100], ht.Pose())
    with pytest.raises(ValueError, match="depth_mm"):
        camera.depth_to_points(good.astype(np.int32))


def test_pose_arrays_are_checked(tracker):
    with pytest.raises(ValueError, match=r"shape \(N, 26\)"):
        tracker.render_depth(np.zeros((3, 25)))
    with pytest.raises(ValueError, match="empty"):
        tracker.render_depth(np.zeros((0, 26)))
    with pytest.raises(ValueError, match="real numbers"):
        tracker.render_depth(np.array(["a"] * 26))
    bad = ht.Pose().as_array()
    bad[16] = np.nan
    with pytest.raises(ht.InvalidArgumentError) as ei:
        tracker.render_depth(bad)
    assert ei.value.name == "HT_ERR_INVALID_ARG" and "pose 0" in ei.value.message
    # the README: InvalidArgumentError is a HandtrackError and a ValueError
    with pytest.raises(ValueError) as ev:
        tracker.render_depth(bad)
    assert isinstance(ev.value, ht.HandtrackError) and ev.value.status == -1
    # float32 and Fortran-order poses are converted, not refused
    p = np.asfortranarray(np.tile(ht.Pose().as_array(), (2, 1)).astype(np.float32))
    assert tracker.render_depth(p).shape == (2, 240, 320)


def test_options_are_checked(camera):
    with pytest.raises(TypeError, match="unknown tracker option 'voxel'"):
        ht.Tracker(camera, voxel=2.0)
    with pytest.raises(ValueError, match="cost must be one of"):
        ht.Tracker(camera, cost="hausdorff")
    with pytest.raises(ht.InvalidArgumentError) as ei:
        ht.Tracker(camera, voxel_mm=-1.0)
    assert "voxel_mm" in ei.value.message
    with pytest.raises(ht.InvalidArgumentError):
        ht.Tracker(ht.Camera(0, 240))


def test_a_closed_tracker_raises(camera):
    t = ht.Tracker(camera, backend="c")
    t.close()
    t.close()  # twice is fine
    assert t.closed
    depth = np.zeros(camera.shape, np.uint16)
    for call in (lambda: t.track(depth), lambda: t.render_depth(ht.Pose()),
                 lambda: t.distance_volume(np.zeros((1, 3))), lambda: t.costs(depth, ht.Pose()),
                 lambda: t.device, lambda: t.keypoints(ht.Pose())):
        with pytest.raises(ht.HandtrackError) as ei:
            call()
        assert ei.value.name == "HT_ERR_STATE" and "closed" in str(ei.value)


def test_the_context_manager_closes(camera):
    with ht.Tracker(camera, backend="c") as t:
        assert not t.closed and t.device.startswith("C")
    assert t.closed
    with pytest.raises(ht.HandtrackError):
        with t:
            pass


def test_a_dropped_tracker_is_destroyed(camera):
    destroyed = []
    t = ht.Tracker(camera, backend="c")
    real = t._destroy
    t._destroy = lambda h: (destroyed.append(True), real(h))
    del t
    gc.collect()
    assert destroyed == [True]


def test_handtrack_error_carries_status_and_message(tmp_path):
    with pytest.raises(ht.HandtrackError) as ei:
        ht.read_poses_csv(tmp_path / "missing.csv")
    e = ei.value
    assert e.status == -3 and e.name == "HT_ERR_IO"
    assert "missing.csv" in e.message and str(e).startswith("ht_poses_csv_read: HT_ERR_IO: ")
