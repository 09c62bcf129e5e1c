"""Camera, Pose, HandShape and keypoints."""

import math

import numpy as np
import pytest

import handtrack as ht


def test_pose_names_are_the_headers_order():
    assert len(ht.Pose.names) == 26 and len(set(ht.Pose.names)) == 26
    # include/handtrack.h: HT_PALM_TX = 0, HT_MIDDLE_PIP_FLEX = 16, HT_LITTLE_DIP_FLEX = 25
    assert ht.Pose.names[0] == "palm_tx"
    assert ht.Pose.names[16] == "middle_pip_flex"
    assert ht.Pose.names[25] == "little_dip_flex"


def test_pose_named_access_writes_the_array():
    p = ht.Pose()
    for i, name in enumerate(ht.Pose.names):
        setattr(p, name, 0.01 * (i + 1))
    np.testing.assert_array_equal(p.as_array(), 0.01 * np.arange(1, 27))
    assert p["middle_pip_flex"] == p[16] == p.middle_pip_flex == pytest.approx(0.17)
    p["index_mcp_abd"] = -0.2
    assert p.as_array()[11] == -0.2
    with pytest.raises(KeyError, match="no pose parameter"):
        p["middle_pip"]


def test_pose_default_and_array_round_trip():
    p = ht.Pose.default()
    a = p.as_array()
    assert a.shape == (26,) and a.dtype == np.float64
    np.testing.assert_array_equal(a[:3], [0, 0, 450])
    np.testing.assert_array_equal(a[3:], 0)
    q = ht.Pose.from_array(a + 1)
    np.testing.assert_array_equal(q.as_array(), a + 1)
    a[0] = 99  # as_array is a copy
    assert p.palm_tx == 0
    assert ht.Pose(palm_tz=300.0).palm_tz == 300.0
    with pytest.raises(ValueError, match=r"shape \(26\)"):
        ht.Pose.from_array(np.zeros(25))


def test_pose_limits():
    lo, hi = ht.Pose.limits()
    assert lo.shape == hi.shape == (26,)
    assert np.all(lo < hi)
    assert np.all(np.isinf(lo[:3])) and np.all(np.isinf(hi[:3]))
    np.testing.assert_array_equal(lo[3:6], -math.pi)
    np.testing.assert_array_equal(hi[3:6], math.pi)
    assert ht.Pose().within_limits()
    assert not ht.Pose(middle_pip_flex=hi[16] + 0.1).within_limits()


def test_keypoints_keep_the_shapes_bone_lengths():
    shape = ht.HandShape()
    for pose in (ht.Pose(), ht.Pose(palm_rx=0.3, palm_rz=-0.5, middle_mcp_flex=0.6,
                                    middle_pip_flex=0.9, middle_dip_flex=0.4, index_mcp_abd=0.1)):
        kp = ht.keypoints(pose, shape)
        assert kp.shape == (21, 3)
        # middle finger: MCP(9) -> PIP(10) -> DIP(11) -> tip(12)
        bones = np.linalg.norm(np.diff(kp[9:13], axis=0), axis=1)
        np.testing.assert_allclose(bones, shape.finger_length_mm[2] * shape.scale, rtol=1e-9)
        names = ht.KEYPOINT_NAMES
        assert names[10] == "middle_pip" and names[0] == "wrist"


def test_keypoints_follow_the_palm_translation(tracker):
    a = tracker.keypoints(ht.Pose())
    b = tracker.keypoints(ht.Pose(palm_tx=10.0, palm_ty=-5.0, palm_tz=470.0))
    np.testing.assert_allclose(b - a, np.broadcast_to([10.0, -5.0, 20.0], a.shape), atol=1e-9)


def test_camera_default_json_round_trip_and_check(tmp_path):
    cam = ht.Camera.default()
    assert (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy) == (320, 240, 285, 285, 160, 120)
    assert cam.shape == (240, 320)
    c2 = ht.Camera(640, 480, 570.5, 571.25, 319.5, 239.5)
    c2.write_json(tmp_path / "camera.json")
    assert ht.Camera.read_json(tmp_path / "camera.json") == c2
    with pytest.raises(ht.InvalidArgumentError) as ei:
        ht.Camera(320, 240, fx=-1).check()
    assert isinstance(ei.value, ValueError)
    assert ei.value.name == "HT_ERR_INVALID_ARG" and ei.value.message


def test_depth_to_points_matches_the_pinhole_formula(camera, rng):
    depth = rng.integers(0, 3000, size=camera.shape, dtype=np.uint16)
    depth[rng.random(camera.shape) < 0.3] = 0
    pts = camera.depth_to_points(depth, 500, 2500)
    v, u = np.nonzero((depth > 0) & (depth >= 500) & (depth <= 2500))
    z = depth[v, u].astype(np.float64)
    want = np.stack([(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z], 1)
    np.testing.assert_array_equal(pts, want.astype(np.float32))
    assert camera.depth_to_points(depth).shape[0] == np.count_nonzero(depth)


def test_hand_shape_json_and_check(tmp_path):
    s = ht.HandShape()
    assert s.finger_length_mm.shape == (5, 3) and s.finger_radius_mm.shape == (5, 4)
    s.check()
    (tmp_path / "shape.json").write_text('{"scale": 1.1}')
    t = ht.HandShape.read_json(tmp_path / "shape.json")
    assert t.scale == 1.1
    np.testing.assert_array_equal(t.finger_length_mm, s.finger_length_mm)
    with pytest.raises(ht.HandtrackError):
        ht.HandShape(scale=-1.0).check()
    with pytest.raises(ht.HandtrackError) as ei:
        ht.HandShape.read_json(tmp_path / "absent.json")
    assert "absent.json" in str(ei.value)
