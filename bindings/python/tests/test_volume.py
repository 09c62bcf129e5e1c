"""distance_volume against scipy's exact Euclidean distance transform."""

import numpy as np
import pytest
from scipy import ndimage

import handtrack as ht


def occupancy(points, vol):
    """The feature voxels: those the points fall in, computed as the header
    defines the grid (voxel (x, y, z) spans origin + voxel * [x, x + 1))."""
    dist, origin, voxel = vol
    nz, ny, nx = dist.shape
    idx = np.floor((points.astype(np.float64) - origin) / voxel).astype(np.int64)
    idx = np.clip(idx, 0, [nx - 1, ny - 1, nz - 1])
    occ = np.zeros(dist.shape, dtype=bool)
    occ[idx[:, 2], idx[:, 1], idx[:, 0]] = True
    return occ


def clouds(tracker, camera, rng):
    blob = rng.uniform([-40, -30, 400], [40, 50, 470], size=(500, 3)).astype(np.float32)
    hand = camera.depth_to_points(tracker.render_depth(ht.Pose(middle_pip_flex=0.8))[0])
    return {"random": blob, "hand": hand, "single": np.array([[1.25, -3.5, 600.0]], np.float32)}


@pytest.mark.parametrize("voxel_mm,margin_mm", [(2.0, 30.0), (3.5, 10.0)])
def test_distance_volume_matches_scipy_edt(tracker, camera, rng, backend, voxel_mm, margin_mm):
    for name, pts in clouds(tracker, camera, rng).items():
        vol = ht.distance_volume(pts, voxel_mm=voxel_mm, margin_mm=margin_mm, backend=backend)
        dist, origin, voxel = vol
        assert dist.dtype == np.float32 and voxel == voxel_mm
        # the box: the cloud's bounds grown by the margin
        np.testing.assert_allclose(origin, pts.min(axis=0).astype(np.float64) - margin_mm)
        assert np.all(origin + voxel * np.array(dist.shape[::-1]) >= pts.max(axis=0))
        occ = occupancy(pts, vol)
        want = ndimage.distance_transform_edt(~occ, sampling=voxel)
        np.testing.assert_allclose(dist, want, rtol=2e-7, atol=0, err_msg=name)
        assert np.all(dist[occ] == 0)


def test_distance_volume_matches_the_edt_package(tracker, camera, rng):
    edt = pytest.importorskip("edt")
    pts = clouds(tracker, camera, rng)["hand"]
    vol = tracker.distance_volume(pts)
    occ = occupancy(pts, vol)
    want = edt.edt(~occ, anisotropy=(vol.voxel_mm,) * 3, black_border=False)
    np.testing.assert_allclose(vol.dist_mm, want, rtol=1e-6)


def test_distance_volume_rejects_bad_clouds(tracker):
    with pytest.raises(ValueError, match=r"shape \(N, 3\)"):
        tracker.distance_volume(np.zeros((10, 2)))
    with pytest.raises(ht.HandtrackError) as ei:
        tracker.distance_volume(np.zeros((0, 3)))
    assert ei.value.name == "HT_ERR_EMPTY"
    with pytest.raises(ht.HandtrackError) as ei:
        ht.distance_volume(np.array([[0, 0, 0], [1e5, 1e5, 1e5]]), voxel_mm=0.5, backend="c")
    assert ei.value.name == "HT_ERR_SIZE" and ei.value.message


def test_cli_volume_file_is_the_documented_grid(cli, tracker, camera, tmp_path):
    """`httrack volume` (docs/reference.md, "Distance volumes"): float32
    .npy indexed [z][y][x], vol.json's origin_mm the corner of voxel 0 and
    shape [nz, ny, nx]; checked against the frame's pixels back-projected
    here by the pinhole formula, voxelized by the documented grid and
    transformed by scipy."""
    import json
    import subprocess

    depth = tracker.render_depth(ht.Pose(middle_pip_flex=0.8, index_mcp_abd=0.2))[0]
    ht.write_depth_png(tmp_path / "d.png", depth)
    subprocess.run([cli, "volume", str(tmp_path / "d.png"), "-o", str(tmp_path / "v.npy"),
                    "--voxel", "3", "--margin", "12", "--backend", "c"],
                   check=True, capture_output=True)
    dist = np.load(tmp_path / "v.npy")
    meta = json.loads((tmp_path / "v.json").read_text())
    assert dist.dtype == np.float32 and list(dist.shape) == meta["shape"]
    assert meta["order"] == "zyx" and meta["voxel_mm"] == 3
    v, u = np.nonzero(depth)
    z = depth[v, u].astype(np.float64)
    pts = np.stack([(u - camera.cx) * z / camera.fx, (v - camera.cy) * z / camera.fy, z], 1)
    pts = pts.astype(np.float32)  # the library's points are float32
    assert meta["points"] == len(pts)
    origin = np.array(meta["origin_mm"])
    np.testing.assert_allclose(origin, pts.min(axis=0) - 12, atol=1e-3)
    occ = occupancy(pts, (dist, origin, 3.0))
    want = ndimage.distance_transform_edt(~occ, sampling=3.0)
    np.testing.assert_allclose(dist, want, rtol=2e-7, atol=0)
