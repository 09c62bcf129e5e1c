"""Torczon's multi-directional search (ht_mds_*) over a Python batch function."""

import ctypes
import math

import numpy as np

from . import _ffi
from ._errors import check
from ._types import as_float_array


class MdsResult:
    """What minimize_mds() found: x (best point), fun (f at x), and the
    counts: evaluations, reused (points that took a value from an earlier
    batch instead of f_batch, see minimize_mds()'s reuse), batches,
    iterations, expansions, contractions,
    restarts, size_rel (mu^e * theta^c since the last (re)start) and stop (which test ended
    the search: "target", "size", "f_spread", "max_iterations",
    "max_evaluations")."""

    __slots__ = ("x", "fun", "evaluations", "reused", "batches", "iterations", "expansions",
                 "contractions", "restarts", "size_rel", "stop")

    def __init__(self, x, res):
        self.x = x
        self.fun = float(res.f_best)
        self.evaluations = int(res.evaluations)
        self.reused = int(res.reused)
        self.batches = int(res.batches)
        self.iterations = int(res.iterations)
        self.expansions = int(res.expansions)
        self.contractions = int(res.contractions)
        self.restarts = int(res.restarts)
        self.size_rel = float(res.size_rel)
        self.stop = _ffi.text(_ffi.lib.ht_mds_stop_name(res.stop))

    def __repr__(self):
        return ("MdsResult(fun=%.10g, evaluations=%d, batches=%d, iterations=%d, stop=%r, x=%s)"
                % (self.fun, self.evaluations, self.batches, self.iterations, self.stop,
                   np.array2string(self.x, precision=6)))


def _bounds_arrays(bounds, n):
    """scipy's conventions: a sequence of n (low, high) pairs (None = no
    bound), or an object with .lb and .ub (scipy.optimize.Bounds)."""
    if bounds is None:
        return None, None
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lo = np.broadcast_to(np.asarray(bounds.lb, dtype=np.float64), (n,)).copy()
        hi = np.broadcast_to(np.asarray(bounds.ub, dtype=np.float64), (n,)).copy()
    else:
        pairs = list(bounds)
        if len(pairs) != n or any(len(p) != 2 for p in pairs):
            raise ValueError("bounds must be %d (low, high) pairs, one per parameter, or a "
                             "scipy.optimize.Bounds" % n)
        lo = np.array([-math.inf if p[0] is None else float(p[0]) for p in pairs])
        hi = np.array([math.inf if p[1] is None else float(p[1]) for p in pairs])
    if np.any(np.isnan(lo)) or np.any(np.isnan(hi)) or np.any(lo > hi):
        raise ValueError("bounds must have low <= high, no NaN")
    return lo, hi


def _options(n, mode, bound_mode, size_tol, f_tol, f_target, max_iterations, max_evaluations,
             max_restarts, mu, theta, reuse):
    o = _ffi.MdsOptions_c()
    _ffi.lib.ht_mds_options_default(ctypes.byref(o))
    if mode not in _ffi.MDS_MODES:
        raise ValueError("mode must be one of %s, got %r" % (sorted(_ffi.MDS_MODES), mode))
    if bound_mode not in _ffi.MDS_BOUNDS:
        raise ValueError("bound_mode must be one of %s, got %r"
                         % (sorted(_ffi.MDS_BOUNDS), bound_mode))
    o.mode = _ffi.MDS_MODES[mode]
    o.bounds = _ffi.MDS_BOUNDS[bound_mode]
    if size_tol is not None:
        o.size_tol = size_tol
    o.f_tol = f_tol
    o.f_target = f_target
    o.max_iterations = int(max_iterations or 0)
    o.max_evaluations = int(max_evaluations or 0)
    o.max_restarts = int(max_restarts or 0)
    o.mu = mu
    o.theta = theta
    o.reuse = 1 if reuse else 0
    return o


class _Callback:
    """Wraps f_batch for C. An exception cannot cross the C frames, so it is
    kept, the callback returns 1 (the search then stops with HT_ERR_CALLBACK)
    and minimize_mds() re-raises it once the C call has returned."""

    def __init__(self, f_batch, n):
        self.f_batch = f_batch
        self.n = n
        self.exc = None
        self.c_fn = _ffi.MdsBatchFn(self)

    def __call__(self, user, x_ptr, k, n, f_ptr):
        try:
            # x is valid only during the call: hand the user a copy.
            x = np.ctypeslib.as_array(x_ptr, shape=(k, n)).copy()
            vals = np.asarray(self.f_batch(x), dtype=np.float64)
            if vals.shape not in ((k,), (k, 1)):
                raise ValueError("f_batch got a (%d, %d) array and must return %d values, "
                                 "returned shape %s" % (k, n, k, vals.shape))
            np.ctypeslib.as_array(f_ptr, shape=(k,))[:] = vals.reshape(k)
            return 0
        except BaseException as e:  # KeyboardInterrupt too: stop the search cleanly
            self.exc = e
            return 1


def _run(f_batch, n, call, bounds, opts):
    lo, hi = _bounds_arrays(bounds, n)
    cb = _Callback(f_batch, n)
    prob = _ffi.MdsProblem_c()
    prob.n = n
    prob.fn = cb.c_fn
    prob.user = None
    if lo is not None:
        prob.lower = lo.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        prob.upper = hi.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    x_best = np.empty(n, dtype=np.float64)
    res = _ffi.MdsResult_c()
    err = _ffi.err_buffer()
    status = call(ctypes.byref(prob), x_best, ctypes.byref(res), err)
    if cb.exc is not None:
        raise cb.exc
    check(status, err, "ht_mds_minimize")
    return MdsResult(x_best, res)


def minimize_mds(f_batch, x0, steps, bounds=None, *, mode="sequential", bound_mode="barrier",
                 size_tol=None, f_tol=0.0, f_target=-math.inf, max_iterations=0,
                 max_evaluations=0, max_restarts=0, mu=2.0, theta=0.5, reuse=True):
    """Minimises f with Torczon's multi-directional search from the simplex
    x0, x0 + steps[i] e_i.

    f_batch(x) gets a (k, n) float64 array (one point per row) and returns k
    values; a non-finite value marks an infeasible point. An exception it
    raises stops the search and propagates from here.
    steps: one number or n, non-zero. bounds: n (low, high) pairs (None = no
    bound) or a scipy.optimize.Bounds; bound_mode "barrier" never evaluates
    a point outside, "project" projects it onto the box. mode "speculative"
    evaluates reflection, expansion and contraction as one batch of 3n.
    Stops at the first of: best f <= f_target; simplex size <= size_tol
    (default 1e-8) of the start; f spread <= f_tol (0: off); max_iterations;
    max_evaluations (0: no limit). max_restarts: when the size or f-spread
    test fires after an improvement, restart from the best point with the
    start edges, at most this many times (0: Torczon as published; restarts
    help on bounds). reuse (default True): a point equal, bit for bit, to one
    of the last 4 (n + 1) points passed to f_batch is not passed again; it
    takes the value it got (the result's reused counts them): the same
    search with an f that gives a point the same value every time, in fewer
    evaluations. Returns an MdsResult.
    """
    x0 = as_float_array(x0, "x0", shape=(None,))
    n = x0.shape[0]
    if n == 0:
        raise ValueError("x0 must have at least one parameter")
    st = np.asarray(steps, dtype=np.float64)
    steps = as_float_array(np.broadcast_to(st, (n,)) if st.ndim == 0 else st, "steps",
                           shape=(n,))
    opts = _options(n, mode, bound_mode, size_tol, f_tol, f_target, max_iterations,
                    max_evaluations, max_restarts, mu, theta, reuse)

    def call(prob, x_best, res, err):
        return _ffi.lib.ht_mds_minimize(prob, x0, steps, ctypes.byref(opts), None, 0, x_best,
                                        res, err, len(err))

    return _run(f_batch, n, call, bounds, opts)


def minimize_mds_simplex(f_batch, simplex, bounds=None, **kwargs):
    """minimize_mds() from a given start simplex: (n + 1, n), vertices as rows."""
    simplex = as_float_array(simplex, "simplex", shape=(None, None))
    n = simplex.shape[1]
    if simplex.shape[0] != n + 1 or n == 0:
        raise ValueError("simplex must have shape (n + 1, n), got %s" % (simplex.shape,))
    opts = _options(n, kwargs.pop("mode", "sequential"), kwargs.pop("bound_mode", "barrier"),
                    kwargs.pop("size_tol", None), kwargs.pop("f_tol", 0.0),
                    kwargs.pop("f_target", -math.inf), kwargs.pop("max_iterations", 0),
                    kwargs.pop("max_evaluations", 0), kwargs.pop("max_restarts", 0),
                    kwargs.pop("mu", 2.0),
                    kwargs.pop("theta", 0.5), kwargs.pop("reuse", True))
    if kwargs:
        raise TypeError("unknown arguments: %s" % ", ".join(kwargs))

    def call(prob, x_best, res, err):
        return _ffi.lib.ht_mds_minimize_simplex(prob, simplex, ctypes.byref(opts), None, 0,
                                                x_best, res, err, len(err))

    return _run(f_batch, n, call, bounds, opts)
