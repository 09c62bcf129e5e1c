"""The sequence format: depth PNG, camera.json, poses.csv, keypoints.csv."""

import numpy as np
import pytest

import handtrack as ht


def test_depth_png_round_trip(tmp_path, rng):
    d = rng.integers(0, 65536, size=(37, 53), dtype=np.uint16)
    d[0, 0], d[-1, -1] = 0, 65535
    ht.write_depth_png(tmp_path / "d.png", d)
    assert ht.depth_png_size(tmp_path / "d.png") == (53, 37)
    np.testing.assert_array_equal(ht.read_depth_png(tmp_path / "d.png"), d)


def test_depth_png_size_mismatch_and_missing_file(tmp_path, camera):
    ht.write_depth_png(tmp_path / "d.png", np.zeros((10, 12), np.uint16))
    with pytest.raises(ht.HandtrackError) as ei:
        ht.read_depth_png(tmp_path / "d.png", camera)
    assert ei.value.name == "HT_ERR_SIZE"
    with pytest.raises(ht.HandtrackError) as ei:
        ht.read_depth_png(tmp_path / "nope.png")
    assert ei.value.name == "HT_ERR_IO" and "nope.png" in ei.value.message


def test_poses_and_keypoints_csv_round_trip_exactly(tmp_path, rng):
    poses = rng.normal(size=(7, 26))
    ht.write_poses_csv(tmp_path / "poses.csv", poses)
    np.testing.assert_array_equal(ht.read_poses_csv(tmp_path / "poses.csv"), poses)
    header = (tmp_path / "poses.csv").read_text().splitlines()[0]
    assert header == "frame," + ",".join(ht.Pose.names)
    kp = rng.normal(size=(7, 21, 3)) * 100
    ht.write_keypoints_csv(tmp_path / "keypoints.csv", kp)
    np.testing.assert_array_equal(ht.read_keypoints_csv(tmp_path / "keypoints.csv"), kp)
    ht.write_poses_csv(tmp_path / "one.csv", ht.Pose(palm_tx=1.5))
    assert ht.read_poses_csv(tmp_path / "one.csv")[0, 0] == 1.5


def test_sequence_write_and_open(tmp_path, camera, rng):
    depths = [rng.integers(0, 2000, size=camera.shape, dtype=np.uint16) for _ in range(3)]
    poses = np.stack([ht.Pose(palm_tx=i).as_array() for i in range(3)])
    kp = np.stack([ht.keypoints(p) for p in poses])
    seq = ht.Sequence.write(tmp_path / "seq", camera, depths, poses, kp)
    assert len(seq) == 3 and seq.camera == camera
    assert seq.frame_names == ["000000.png", "000001.png", "000002.png"]
    for i, d in enumerate(seq):
        np.testing.assert_array_equal(d, depths[i])
    np.testing.assert_array_equal(seq[-1], depths[2])
    np.testing.assert_array_equal(seq.poses, poses)
    np.testing.assert_array_equal(seq.keypoints, kp)
    assert seq.pose(2).palm_tx == 2
    with pytest.raises(IndexError):
        seq[3]


def test_sequence_numbers_frames_by_file_name(tmp_path, camera):
    depths = [np.full(camera.shape, 500 + i, np.uint16) for i in range(3)]
    ht.Sequence.write(tmp_path / "seq", camera, depths)
    (tmp_path / "seq" / "depth" / "000001.png").unlink()
    (tmp_path / "seq" / "depth" / "notes.png").write_bytes(b"")
    with pytest.warns(UserWarning, match=r"1 of the 3 frames have no depth file \(frame 000001\)"):
        seq = ht.Sequence(tmp_path / "seq")
    assert len(seq) == 3 and seq.poses is None and seq.missing == 1
    assert [seq.has_frame(i) for i in (0, 1, 2, 3, -1)] == [True, False, True, False, True]
    assert seq[2][0, 0] == 502
    with pytest.raises(ht.HandtrackError) as ei:
        seq[1]
    assert ei.value.name == "HT_ERR_IO" and "000001.png" in ei.value.message


def test_sequence_with_a_stray_far_frame_says_so_once(tmp_path, camera):
    """A depth/999999.png beside 6 frames: one warning with the count and
    the range, not a million names; has_frame() tells the files apart."""
    import warnings
    depths = [np.full(camera.shape, 500 + i, np.uint16) for i in range(6)]
    ht.Sequence.write(tmp_path / "seq", camera, depths)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no gap: no warning
        assert len(ht.Sequence(tmp_path / "seq")) == 6
    ht.write_depth_png(tmp_path / "seq" / "depth" / "999999.png", depths[0])
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        seq = ht.Sequence(tmp_path / "seq")
    assert [str(x.message) for x in w] == [
        "%s: 999,993 of the 1,000,000 frames have no depth file (between 000006 and 999998)"
        % (tmp_path / "seq" / "depth")]
    assert len(seq) == 1000000 and seq.missing == 999993
    assert seq.has_frame(5) and not seq.has_frame(6) and seq.has_frame(999999)
    assert seq[999999][0, 0] == 500 and seq.depth_path(7).endswith("000007.png")
    with pytest.raises(ht.HandtrackError):
        seq[6]


def test_sequence_pose_of_a_header_only_poses_csv_says_so(tmp_path, camera):
    seq = ht.Sequence.write(tmp_path / "seq", camera, np.zeros((2, camera.height, camera.width),
                                                              np.uint16))
    with open(tmp_path / "seq" / "poses.csv", "w") as f:  # the header alone
        f.write("frame," + ",".join(ht.PARAM_NAMES) + "\n")
    s = ht.Sequence(tmp_path / "seq")
    with pytest.raises(LookupError, match=r"has 0 poses \(a header only\): none for frame 0"):
        s.pose(0)


def test_csv_from_a_later_first_frame(tmp_path, rng):
    """`httrack track --frames A:B` writes rows for frames A..B-1: the strict
    readers refuse them naming the first frame; with_first_frame reads them."""
    poses = rng.normal(size=(3, 26))
    ht.write_poses_csv(tmp_path / "p.csv", poses)
    kp = rng.normal(size=(3, 21, 3))
    ht.write_keypoints_csv(tmp_path / "k.csv", kp)
    for name in ("p.csv", "k.csv"):  # renumber the rows 8, 9, 10
        lines = (tmp_path / name).read_text().splitlines()
        lines[1:] = ["%d,%s" % (8 + i, l.split(",", 1)[1]) for i, l in enumerate(lines[1:])]
        (tmp_path / name).write_text("\n".join(lines) + "\n")
    with pytest.raises(ht.HandtrackError, match="frame is 8, expected 0.*_read_frames"):
        ht.read_poses_csv(tmp_path / "p.csv")
    first, got = ht.read_poses_csv(tmp_path / "p.csv", with_first_frame=True)
    assert first == 8
    np.testing.assert_array_equal(got, poses)
    first, got = ht.read_keypoints_csv(tmp_path / "k.csv", with_first_frame=True)
    assert first == 8
    np.testing.assert_array_equal(got, kp)
    # frames must still follow one another
    text = (tmp_path / "p.csv").read_text().replace("\n9,", "\n10,", 1)
    (tmp_path / "p.csv").write_text(text)
    with pytest.raises(ht.HandtrackError, match="frame is 10, expected 9"):
        ht.read_poses_csv(tmp_path / "p.csv", with_first_frame=True)
    (tmp_path / "empty.csv").write_text("frame," + ",".join(ht.PARAM_NAMES) + "\n")
    assert ht.read_poses_csv(tmp_path / "empty.csv", with_first_frame=True)[0] == 0
