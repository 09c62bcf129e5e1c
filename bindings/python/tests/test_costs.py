"""The cost functions over a batch (ht_evaluate_costs) against scipy and
numpy: d1 and d2 in both directions (kd-tree queries, scipy's directed
Hausdorff distance), the silhouette cost, and the two-sided cost's data term
computed from the depth images.

The model cloud B of a pose is what the renderer draws: its depth pixels
back-projected. The library scores the renderer's float depth; the binding
sees ht_render_depth()'s depth rounded to whole mm, so each oracle point
lies within 0.5 mm * |(u - cx) / fx, (v - cy) / fy, 1| of the library's.
d1 (a mean of 1-Lipschitz distances) and d2 (their max) therefore move by at
most that much: that bound, plus float rounding, is the tolerance.
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree
from scipy.spatial.distance import directed_hausdorff

import handtrack as ht

pytestmark = pytest.mark.skipif(not ht._ffi.has("ht_evaluate_costs"),
                                reason="library has no ht_evaluate_costs")

DEPTH_MIN, DEPTH_MAX = 100.0, 2000.0


def rounding_bound(camera):
    u = np.array([0, camera.width - 1])
    v = np.array([0, camera.height - 1])
    ray = np.sqrt(1 +
                  np.max(((u - camera.cx) / camera.fx) ** 2) +
                  np.max(((v - camera.cy) / camera.fy) ** 2))
    return 0.5 * ray + 1e-3


@pytest.fixture(scope="module")
def scene(camera):
    """An observed frame (one pose, plus a far wall beyond the depth range)
    and candidate poses around it."""
    with ht.Tracker(camera, backend="c") as t:
        truth = ht.Pose(palm_tx=-10.0, palm_rz=0.2, index_mcp_flex=0.5, middle_pip_flex=1.0,
                        ring_mcp_abd=-0.1)
        obs = t.render_depth(truth)[0]
        obs[obs == 0] = 2500  # background, outside [100, 2000] mm: segmented away
        cands = [truth.copy()]
        for kw in ({"palm_tx": 0.0}, {"palm_tz": 470.0}, {"middle_pip_flex": 0.0},
                   {"palm_rx": 0.4, "little_mcp_flex": 1.0}, {"thumb_cmc_abd": 0.6}):
            p = truth.copy()
            for k, v in kw.items():
                setattr(p, k, v)
            cands.append(p)
        model = t.render_depth(cands)
    return obs, cands, model


def observed_points(camera, obs):
    return camera.depth_to_points(obs, DEPTH_MIN, DEPTH_MAX).astype(np.float64)


def costs_of(camera, kind, obs, poses, backend="c"):
    with ht.Tracker(camera, cost=kind, backend=backend, depth_min_mm=DEPTH_MIN,
                    depth_max_mm=DEPTH_MAX) as t:
        return t.costs(obs, poses)


def test_d1_model_matches_a_kdtree_query(camera, scene):
    obs, cands, model = scene
    a = observed_points(camera, obs)
    tree = cKDTree(a)
    got = costs_of(camera, "d1-model", obs, cands)
    want = np.array([tree.query(camera.depth_to_points(m).astype(np.float64))[0].mean()
                     for m in model])
    tol = rounding_bound(camera)
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)
    # The test tells the directions apart: observed -> model is another number.
    reverse = np.array([cKDTree(camera.depth_to_points(m)).query(a)[0].mean() for m in model])
    assert np.max(np.abs(reverse - got)) > 4 * tol
    print("d1 library", np.round(got, 3), "kd-tree", np.round(want, 3))


def test_d2_model_matches_scipy_directed_hausdorff(camera, scene):
    obs, cands, model = scene
    a = observed_points(camera, obs)
    got = costs_of(camera, "d2-model", obs, cands)
    want = np.array([directed_hausdorff(camera.depth_to_points(m).astype(np.float64), a)[0]
                     for m in model])
    tol = rounding_bound(camera)
    np.testing.assert_allclose(got, want, rtol=0, atol=tol)
    reverse = np.array([directed_hausdorff(a, camera.depth_to_points(m))[0] for m in model])
    assert np.max(np.abs(reverse - got)) > 4 * tol
    print("d2 library", np.round(got, 3), "scipy", np.round(want, 3))


def test_d1_and_d2_are_the_papers_direction_data_to_model(camera, scene):
    """The paper's eq. 1 and 2: over the observed points a, the distance to
    the nearest model point."""
    obs, cands, model = scene
    a = observed_points(camera, obs)
    d1 = costs_of(camera, "d1", obs, cands)
    d2 = costs_of(camera, "d2", obs, cands)
    want1 = np.array([cKDTree(camera.depth_to_points(m).astype(np.float64)).query(a)[0].mean()
                      for m in model])
    want2 = np.array([directed_hausdorff(a, camera.depth_to_points(m).astype(np.float64))[0]
                      for m in model])
    tol = rounding_bound(camera)
    np.testing.assert_allclose(d1, want1, rtol=0, atol=tol)
    np.testing.assert_allclose(d2, want2, rtol=0, atol=tol)
    assert np.argmin(d1) == 0 and np.argmin(d2) == 0
    print("d1", np.round(d1, 3), "d2", np.round(d2, 3))


def test_fd_is_f_plus_the_data_term_of_the_depth_images(camera, scene):
    """fd - f = w * the mean over the observed pixels of min(|z_obs -
    z_model|, tau), tau where the model is absent. The images here are
    rounded to whole mm, the library's model depth is not: within 0.5 mm
    per pixel."""
    obs, cands, model = scene
    o = (obs >= DEPTH_MIN) & (obs <= DEPTH_MAX)
    for w, tau in ((1.0, 25.0), (0.5, 10.0)):
        with ht.Tracker(camera, cost="fd", backend="c", fd_weight=w, fd_tau_mm=tau,
                        depth_min_mm=DEPTH_MIN, depth_max_mm=DEPTH_MAX) as t:
            fd = t.costs(obs, cands)
        f = costs_of(camera, "f", obs, cands)
        for k, m in enumerate(model):
            zo, zm = obs.astype(np.float64), m.astype(np.float64)
            per = np.where(m > 0, np.minimum(np.abs(zo - zm), tau), tau)[o]
            want = w * per.mean()
            assert abs((fd[k] - f[k]) - want) <= 0.5 * w + 1e-6, (k, fd[k] - f[k], want)
        assert np.argmin(fd) == 0
    with ht.Tracker(camera, cost="fd", backend="c", fd_weight=0.0, depth_min_mm=DEPTH_MIN,
                    depth_max_mm=DEPTH_MAX) as t:
        np.testing.assert_array_equal(t.costs(obs, cands), costs_of(camera, "f", obs, cands))


def test_silhouette_is_xor_over_union(camera, scene):
    obs, cands, model = scene
    got = costs_of(camera, "silhouette", obs, cands)
    o = (obs > 0) & (obs >= DEPTH_MIN) & (obs <= DEPTH_MAX)
    want = [np.count_nonzero((m > 0) ^ o) / np.count_nonzero((m > 0) | o) for m in model]
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
    assert got[0] == 0.0


@pytest.mark.parametrize("kind", ["f", "f-nearest"])
def test_f_is_within_a_voxel_diagonal_of_d1(camera, scene, backend, kind):
    """cost.h: |F - d1| <= sqrt(3) * voxel_mm for a model cloud inside the box."""
    obs, cands, model = scene
    f = costs_of(camera, kind, obs, cands, backend)
    d1 = costs_of(camera, "d1-model", obs, cands)
    assert np.all(np.abs(f - d1) <= np.sqrt(3) * 2.0 + 1e-6)
    assert np.argmin(f) == 0


def test_a_pose_that_renders_nothing_costs_inf(camera, scene):
    obs, cands, _ = scene
    behind = ht.Pose(palm_tz=-500.0)
    for kind in ("f", "fd", "d1", "d2", "d1-model", "d2-model", "silhouette"):
        c = costs_of(camera, kind, obs, [cands[0], behind])
        assert np.isfinite(c[0]) and c[1] == np.inf


def test_an_empty_observation_is_no_hand(camera, scene):
    _, cands, _ = scene
    with pytest.raises(ht.NoHandError) as ei:
        costs_of(camera, "f", np.zeros(camera.shape, np.uint16), cands)
    assert ei.value.name == "HT_ERR_NO_HAND" and "100" in ei.value.message


def test_f_trilinear_is_scipys_map_coordinates_on_the_same_volume(camera, backend):
    """F (trilinear) against scipy: the distance volume of the observed
    cloud (Tracker.distance_volume, the same points and grid the cost
    uses), looked up by scipy.ndimage.map_coordinates (order 1, mode
    "nearest": constant beyond the outermost voxel centres) at each model
    point's lattice coordinate (q - origin) / voxel - 1/2, q the point
    clamped into the box, plus |x - q| for points outside it (cost.h).
    The model points come from the depth rounded to mm, the library's from
    the float depth; on 12 poses, 15 mm / 0.2 rad / 0.3 rad around the
    observed one, the means differed by at most 0.007 mm: bound 0.012 mm.
    The kernel's lookup half a voxel off (tried) moved them by up to
    0.047 mm and fails it; a swapped weight, which a smooth distance field
    hides (0.004-0.026 mm), is test_cost.c's random-volume oracle's to
    catch."""
    from scipy.ndimage import map_coordinates

    with ht.Tracker(camera, backend=backend, cost="f") as t:
        truth = ht.Pose(palm_tx=-10.0, palm_rz=0.2, index_mcp_flex=0.5, middle_pip_flex=1.0)
        obs = t.render_depth(truth)[0]
        vol = t.distance_volume(camera.depth_to_points(obs, DEPTH_MIN, DEPTH_MAX))
        rng = np.random.default_rng(1)
        cands = []
        for _ in range(12):
            p = truth.as_array()
            p[:3] += rng.uniform(-15, 15, 3)
            p[3:6] += rng.uniform(-0.2, 0.2, 3)
            p[6:] += rng.uniform(-0.3, 0.3, 20)
            cands.append(ht.Pose(p))
        f = t.costs(obs, cands)
        depth = t.render_depth(cands)
    lo = vol.origin_mm
    hi = lo + vol.voxel_mm * np.array(vol.dist_mm.shape[::-1])
    data = vol.dist_mm.astype(np.float64)
    diffs, outside = [], 0
    for k in range(len(cands)):
        b = camera.depth_to_points(depth[k]).astype(np.float64)
        q = np.clip(b, lo, hi)
        c = (q - lo) / vol.voxel_mm - 0.5
        want = (map_coordinates(data, [c[:, 2], c[:, 1], c[:, 0]], order=1, mode="nearest") +
                np.linalg.norm(b - q, axis=1)).mean()
        diffs.append(f[k] - want)
        outside += int((q != b).any(axis=1).sum())
    print("F - scipy per pose (mm):", np.round(diffs, 4), "points outside the box:", outside)
    assert outside > 0  # the clamp is exercised
    assert np.max(np.abs(diffs)) < 0.012
