"""minimize_mds (Torczon's multi-directional search) against scipy."""

import math

import numpy as np
import pytest
from scipy.optimize import Bounds, minimize, rosen

import handtrack as ht


def rosen_batch(x):
    x = np.asarray(x)
    return np.sum(100.0 * (x[:, 1:] - x[:, :-1] ** 2) ** 2 + (1 - x[:, :-1]) ** 2, axis=1)


class Counted:
    """A batch objective that records the shapes it was called with."""

    def __init__(self, f):
        self.f = f
        self.shapes = []
        self.points = []

    def __call__(self, x):
        self.shapes.append(x.shape)
        self.points.append(x.copy())
        return self.f(x)


@pytest.mark.parametrize("x0", [[-1.2, 1.0], [-1.2, 1.0, -1.2, 1.0]])
def test_rosenbrock_same_minimum_as_nelder_mead(x0, record_property):
    n = len(x0)
    f = Counted(rosen_batch)
    mds = ht.minimize_mds(f, x0, 0.5, size_tol=1e-8, max_evaluations=2_000_000)
    nm = minimize(rosen, x0, method="Nelder-Mead",
                  options={"xatol": 1e-8, "fatol": 1e-12, "maxfev": 200_000, "maxiter": 200_000})
    assert nm.success
    np.testing.assert_allclose(mds.x, np.ones(n), atol=1e-4)
    np.testing.assert_allclose(nm.x, np.ones(n), atol=1e-4)
    np.testing.assert_allclose(mds.x, nm.x, atol=2e-4)
    assert mds.fun < 1e-8 and nm.fun < 1e-8
    assert mds.stop == "size"
    # the counts the result reports are what the callback saw
    assert mds.evaluations == sum(s[0] for s in f.shapes)
    assert mds.batches == len(f.shapes)
    assert mds.fun == pytest.approx(rosen(mds.x), abs=0, rel=1e-15)
    line = ("Rosenbrock n=%d from %s: MDS %d evaluations in %d batches, %d iterations, "
            "f=%.3g, stop=%s; Nelder-Mead %d evaluations, %d iterations, f=%.3g"
            % (n, x0, mds.evaluations, mds.batches, mds.iterations, mds.fun, mds.stop,
               nm.nfev, nm.nit, nm.fun))
    print("\n" + line)
    record_property("evaluation_counts", line)


def mds_reference(f, x0, step, iterations, mu=2.0, theta=0.5):
    """The header's sequential iteration, written out in numpy: reflect,
    then expand or contract; the best vertex becomes v0 (v0 stays on ties)."""
    n = len(x0)
    v = np.vstack([x0, x0 + step * np.eye(n)])
    fv = f(v)
    evals, expansions, contractions = n + 1, 0, 0
    b = int(np.argmin(fv))
    v[[0, b]], fv[[0, b]] = v[[b, 0]], fv[[b, 0]]
    for _ in range(iterations):
        r = 2 * v[0] - v[1:]
        fr = f(r)
        evals += n
        if fr.min() < fv[0]:
            e = v[0] - mu * (v[1:] - v[0])
            fe = f(e)
            evals += n
            if fe.min() < fr.min():
                v[1:], fv[1:] = e, fe
                expansions += 1
            else:
                v[1:], fv[1:] = r, fr
        else:
            v[1:] = v[0] + theta * (v[1:] - v[0])
            fv[1:] = f(v[1:])
            evals += n
            contractions += 1
        j = int(np.argmin(fv))
        if fv[j] < fv[0]:
            v[[0, j]], fv[[0, j]] = v[[j, 0]], fv[[j, 0]]
    return v[0], fv[0], evals, expansions, contractions


@pytest.mark.parametrize("iterations", [10, 1000])
def test_sequential_search_follows_the_headers_iteration(iterations):
    x0 = np.array([-1.2, 1.0])
    x, fx, evals, e, c = mds_reference(rosen_batch, x0, 0.5, iterations)
    # reuse (the default) passes no point again that the last 4 (n + 1)
    # evaluations had: the same search, its points counted as reused
    for reuse in (False, True):
        r = ht.minimize_mds(rosen_batch, x0, 0.5, max_iterations=iterations, size_tol=0,
                            reuse=reuse)
        np.testing.assert_array_equal(r.x, x)
        assert (r.fun, r.evaluations + r.reused, r.expansions, r.contractions) == \
            (fx, evals, e, c)
        assert r.iterations == iterations and r.stop == "max_iterations"
        assert (r.reused > 0) == reuse


@pytest.mark.parametrize("mode", ["sequential", "speculative"])
def test_reuse_passes_no_recent_point_again(mode):
    """The points f_batch gets: without reuse some come back within 4 (n + 1)
    evaluations (Torczon's lattice: the expansion point is the next
    reflection); with it none does, and the search is the same."""
    n = 4
    runs = {}
    for reuse in (False, True):
        f = Counted(rosen_batch)
        r = ht.minimize_mds(f, np.zeros(n), 0.3, max_iterations=300, mode=mode, reuse=reuse)
        pts = np.vstack(f.points)
        window = 4 * (n + 1)
        again = sum(any(np.array_equal(pts[i], pts[j]) for j in range(max(0, i - window), i))
                    for i in range(len(pts)))
        runs[reuse] = (r, again, len(pts))
    (a, again_a, pts_a), (b, again_b, pts_b) = runs[False], runs[True]
    print("%s: %d evaluations, %d again within the window; with reuse %d, %d reused"
          % (mode, pts_a, again_a, pts_b, b.reused))
    assert again_a > 0 and again_b == 0
    assert pts_a == a.evaluations and pts_b == b.evaluations
    assert b.evaluations + b.reused == a.evaluations and a.reused == 0
    np.testing.assert_array_equal(a.x, b.x)
    assert (a.fun, a.iterations, a.expansions, a.contractions) == \
        (b.fun, b.iterations, b.expansions, b.contractions)


def test_batches_are_the_simplex_and_the_steps():
    n = 3
    seq = Counted(rosen_batch)
    spec = Counted(rosen_batch)
    # without reuse, which takes points already evaluated out of a batch
    a = ht.minimize_mds(seq, np.zeros(n), 0.3, max_iterations=40, reuse=False)
    b = ht.minimize_mds(spec, np.zeros(n), 0.3, max_iterations=40, mode="speculative",
                        reuse=False)
    assert seq.shapes[0] == (n + 1, n) and spec.shapes[0] == (n + 1, n)
    assert set(seq.shapes[1:]) == {(n, n)}
    assert set(spec.shapes[1:]) == {(3 * n, n)}
    # Same decisions, so the same iterations; the extra points can only help.
    assert a.iterations == b.iterations == 40
    assert (a.expansions, a.contractions) == (b.expansions, b.contractions)
    assert b.fun <= a.fun


def test_simplex_start_equals_the_steps_start():
    x0, steps = np.array([0.5, -0.5]), np.array([0.25, -0.125])
    a = ht.minimize_mds(rosen_batch, x0, steps, max_iterations=200)
    b = ht.minimize_mds_simplex(rosen_batch, np.vstack([x0, x0 + np.diag(steps)]),
                                max_iterations=200)
    np.testing.assert_array_equal(a.x, b.x)
    assert (a.fun, a.evaluations, a.iterations) == (b.fun, b.evaluations, b.iterations)


def test_barrier_bounds_are_never_evaluated_outside():
    f = Counted(lambda x: np.sum((x - 3.0) ** 2, axis=1))
    r = ht.minimize_mds(f, [0.5, 0.5], 0.25, bounds=[(0, 2), (None, 1)], max_restarts=10)
    pts = np.vstack(f.points)
    assert np.all((pts[:, 0] >= 0) & (pts[:, 0] <= 2) & (pts[:, 1] <= 1))
    np.testing.assert_allclose(r.x, [2, 1], atol=1e-6)
    r2 = ht.minimize_mds(lambda x: np.sum((x - 3.0) ** 2, axis=1), [0.5, 0.5], 0.25,
                         bounds=Bounds([0, -np.inf], [2, 1]), bound_mode="project",
                         max_restarts=10)
    np.testing.assert_allclose(r2.x, [2, 1], atol=1e-6)


def test_start_outside_the_bounds_is_infeasible():
    with pytest.raises(ht.HandtrackError) as ei:
        ht.minimize_mds(rosen_batch, [3.0, 0.0], 0.1, bounds=[(0, 2), (0, 2)])
    assert ei.value.name == "HT_ERR_INFEASIBLE" and ei.value.message


def test_an_exception_in_f_batch_propagates():
    calls = []

    def f(x):
        calls.append(len(x))
        if len(calls) == 3:
            raise ZeroDivisionError("from the objective")
        return rosen_batch(x)

    with pytest.raises(ZeroDivisionError, match="from the objective"):
        ht.minimize_mds(f, [0.0, 0.0], 0.1)
    assert len(calls) == 3
    # and the next search runs normally
    assert ht.minimize_mds(rosen_batch, [0.0, 0.0], 0.1, max_iterations=5).iterations == 5


def test_f_batch_must_return_one_value_per_point():
    with pytest.raises(ValueError, match="must return 2 values"):
        ht.minimize_mds(lambda x: np.zeros(len(x) + 1), [0.0], 0.1, max_iterations=3)


def test_non_finite_values_are_infeasible_points():
    # f = inf left of 0: the search must end up at the boundary minimum 0.
    r = ht.minimize_mds(lambda x: np.where(x[:, 0] < 0, np.inf, (x[:, 0] + 1) ** 2),
                        [1.0], 0.5, max_restarts=5)
    assert r.x[0] == pytest.approx(0.0, abs=1e-6)
    assert math.isfinite(r.fun)


def test_argument_errors():
    with pytest.raises(ValueError, match="steps"):
        ht.minimize_mds(rosen_batch, [0.0, 0.0], [0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="bounds"):
        ht.minimize_mds(rosen_batch, [0.0, 0.0], 0.1, bounds=[(0, 1)])
    with pytest.raises(ValueError, match="mode"):
        ht.minimize_mds(rosen_batch, [0.0, 0.0], 0.1, mode="parallel")
    with pytest.raises(ht.HandtrackError) as ei:
        ht.minimize_mds(rosen_batch, [0.0, 0.0], [0.1, 0.0])
    assert ei.value.name == "HT_ERR_INVALID_ARG" and "step" in ei.value.message
