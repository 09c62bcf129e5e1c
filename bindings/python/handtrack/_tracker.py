"""The Tracker handle (ht_tracker) and what needs one."""

import collections
import ctypes

import numpy as np

from . import _ffi
from ._errors import HandtrackError, check, error
from ._types import (
    Camera,
    HandShape,
    Pose,
    as_float_array,
    check_depth,
    keypoints as _keypoints,
    poses_as_array,
)

DistanceVolume = collections.namedtuple("DistanceVolume", ["dist_mm", "origin_mm", "voxel_mm"])
DistanceVolume.__doc__ = """A distance volume: dist_mm is a (nz, ny, nx) float32 array indexed
[z][y][x]; voxel (x, y, z) has its centre at origin_mm + voxel_mm * (x + .5, y + .5, z + .5)."""

_STATS_FIELDS = [name for name, _ in _ffi.FrameStats_c._fields_]
_OPTION_FIELDS = [name for name, _ in _ffi.Options_c._fields_]


def default_options():
    """ht_options_default() as a dict (cost, backend and renderer by name)."""
    c = _ffi.Options_c()
    _ffi.lib.ht_options_default(ctypes.byref(c))
    return _options_to_dict(c)


def renderers_built():
    """The renderer names this libhandtrack was built with, of "osmesa",
    "egl", "opencl" (ht_renderer_built(); "auto" is always there)."""
    return [n for n in ("osmesa", "egl", "opencl")
            if _ffi.lib.ht_renderer_built(_ffi.RENDERERS[n])]


# The options given by name: name -> value, and value -> name.
_NAMED_OPTIONS = {"cost": (_ffi.COSTS, _ffi.COST_NAMES),
                  "backend": (_ffi.BACKENDS, _ffi.BACKEND_NAMES),
                  "renderer": (_ffi.RENDERERS, _ffi.RENDERER_NAMES)}


def _options_to_dict(c):
    d = {}
    for k in _OPTION_FIELDS:
        v = getattr(c, k)
        if k in _NAMED_OPTIONS:
            v = _NAMED_OPTIONS[k][1].get(v, v)
        elif k == "opencl_device":
            v = _ffi.text(v) or None
        elif k in ("speculative", "segment_frame", "reuse_points"):
            v = bool(v)
        d[k] = v
    return d


def _options_c(options):
    """kwargs -> (Options_c, the bytes kept alive for opencl_device)."""
    c = _ffi.Options_c()
    _ffi.lib.ht_options_default(ctypes.byref(c))
    keep = None
    for k, v in options.items():
        if k not in _OPTION_FIELDS:
            raise TypeError("unknown tracker option %r; the options are %s"
                            % (k, ", ".join(_OPTION_FIELDS)))
        if k in _NAMED_OPTIONS:
            if isinstance(v, str):
                names = _NAMED_OPTIONS[k][0]
                if v not in names:
                    raise ValueError("%s must be one of %s, got %r" % (k, sorted(names), v))
                v = names[v]
        elif k == "opencl_device":
            keep = None if v is None else str(v).encode()
            v = keep
        elif k in ("speculative", "segment_frame", "reuse_points"):
            v = 1 if v else 0
        setattr(c, k, v)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_options_check(ctypes.byref(c), err, len(err)), err, "ht_options_check")
    return c, keep


def _stats_dict(s):
    return {k: getattr(s, k) for k in _STATS_FIELDS}


class Tracker:
    """A tracker (ht_tracker): the camera, the hand model, the renderer and
    the compute device (OpenCL or plain C, opened on first need).

    ``Tracker(camera, shape=None, **options)``: options are ht_options'
    fields by name (cost="d2", voxel_mm=2.0, backend="c", max_evals_palm=400,
    ...; see ``default_options()``). Use it as a context manager or call
    close(); a tracker dropped without close() is freed by the garbage
    collector. One tracker must not be used by two threads at once.

    ``tracker.pose`` is where the next ``track()`` starts: set it to the
    initial pose; each track() replaces it with its result.
    """

    def __init__(self, camera=None, shape=None, pose=None, **options):
        self._h = None
        self.camera = Camera.default() if camera is None else camera
        if not isinstance(self.camera, Camera):
            raise TypeError("camera must be a handtrack.Camera, got %s" % type(camera).__name__)
        self.camera.check()
        self.shape = HandShape() if shape is None else shape
        self.shape.check()
        opt, self._device_sel = _options_c(options)
        self._opt = opt
        self.options = _options_to_dict(opt)
        self.pose = Pose() if pose is None else Pose(pose)
        self.last_stats = None
        h = _ffi.TrackerPtr()
        st = _ffi.lib.ht_tracker_create(ctypes.byref(self.camera._to_c()),
                                        ctypes.byref(self.shape._to_c()), ctypes.byref(opt),
                                        ctypes.byref(h))
        check(st, "cannot create the tracker", "ht_tracker_create")
        self._h = h
        self._destroy = _ffi.lib.ht_tracker_destroy  # still reachable in __del__ at exit

    # ---- lifetime ---------------------------------------------------------

    def close(self):
        """Frees the C tracker; later calls raise. Calling it twice is fine."""
        h, self._h = self._h, None
        if h:
            self._destroy(h)

    @property
    def closed(self):
        return not self._h

    def __enter__(self):
        self._handle()
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        if getattr(self, "_h", None):
            self.close()

    def _handle(self):
        if not self._h:
            raise HandtrackError(_ffi.HT_ERR_STATE, "the tracker is closed", "Tracker")
        return self._h

    def _check(self, status, function):
        if status != _ffi.HT_OK:
            raise error(status, _ffi.text(_ffi.lib.ht_tracker_last_error(self._h)), function)

    @property
    def last_error(self):
        return _ffi.text(_ffi.lib.ht_tracker_last_error(self._handle()))

    @property
    def device(self):
        """"OpenCL: <platform> / <device>" or "C (...)" with the reason."""
        return _ffi.text(_ffi.lib.ht_tracker_device(self._handle()))

    @property
    def renderer(self):
        """The renderer in use, "opencl", "osmesa" or "egl" (what
        renderer="auto", the default, chose); opens it. HandtrackError when
        it cannot (also for a renderer this library was built without)."""
        name = _ffi.lib.ht_tracker_renderer(self._handle())
        if name is None:
            raise error(_ffi.HT_ERR_RENDER, self.last_error, "ht_tracker_renderer")
        return _ffi.text(name)

    @property
    def renderer_note(self):
        """Why renderer="auto" did not get the OpenCL ray caster: "" when it
        did or when a renderer was named; else the reason (no OpenCL compute
        backend, or the ray caster's error on this device). Opens the
        renderer; HandtrackError when it cannot."""
        self.renderer  # noqa: B018 (opens it, or raises)
        return _ffi.text(_ffi.lib.ht_tracker_renderer_note(self._handle()))

    # ---- rendering and model ----------------------------------------------

    def render_depth(self, poses):
        """Renders a batch: a Pose, a list of Poses or a (k, 26) array ->
        (k, height, width) uint16 depth in mm, 0 = no hand."""
        h = self._handle()
        arr = poses_as_array(poses)
        out = np.empty((arr.shape[0], self.camera.height, self.camera.width), dtype=np.uint16)
        self._check(_ffi.lib.ht_render_depth(h, arr, arr.shape[0], out), "ht_render_depth")
        return out

    def keypoints(self, pose):
        """(21, 3) keypoints of a pose with this tracker's hand shape."""
        self._handle()
        return _keypoints(pose, self.shape)

    # ---- distance volume --------------------------------------------------

    def distance_volume(self, points_mm):
        """The distance volume of an (N, 3) point cloud (camera mm) with this
        tracker's voxel_mm, margin_mm and max_voxels: DistanceVolume(dist_mm
        (nz, ny, nx) float32, origin_mm (3,), voxel_mm)."""
        h = self._handle()
        pts = as_float_array(points_mm, "points_mm", dtype=np.float32, shape=(None, 3))
        info = _ffi.VolumeInfo_c()
        self._check(_ffi.lib.ht_distance_volume(h, pts, pts.shape[0], ctypes.byref(info), None, 0),
                    "ht_distance_volume")
        out = np.empty((info.nz, info.ny, info.nx), dtype=np.float32)
        self._check(_ffi.lib.ht_distance_volume(h, pts, pts.shape[0], ctypes.byref(info), out,
                                                out.size), "ht_distance_volume")
        return DistanceVolume(out, np.array(info.origin_mm[:]), float(info.voxel_mm))

    # ---- costs and tracking -----------------------------------------------

    def costs(self, observed_depth_mm, poses):
        """Scores a batch of poses against one observed depth image with this
        tracker's cost (options cost=): (k,) float64. F, d1 and d2 are mm; the
        silhouette cost is |model xor observed| / |model or observed|; a pose
        that renders nothing costs inf. The observation is segmented by the
        depth range only. Stats go to ``last_stats``."""
        h = self._handle()
        if not _ffi.has("ht_evaluate_costs"):
            raise NotImplementedError("%s has no ht_evaluate_costs" % _ffi.library_path)
        depth = check_depth(observed_depth_mm, self.camera, "observed_depth_mm")
        arr = poses_as_array(poses)
        out = np.empty(arr.shape[0], dtype=np.float64)
        st = _ffi.FrameStats_c()
        self._check(_ffi.lib.ht_evaluate_costs(h, depth, arr, arr.shape[0], out,
                                               ctypes.byref(st)), "ht_evaluate_costs")
        self.last_stats = _stats_dict(st)
        return out

    def track(self, depth_mm, pose=None):
        """Tracks one frame from `pose` (default: ``self.pose``, the previous
        result): returns (Pose, stats dict of ht_frame_stats) and stores the
        pose in ``self.pose``. NoHandError when segmentation keeps no pixel
        (``self.pose`` is then left as it was)."""
        h = self._handle()
        depth = check_depth(depth_mm, self.camera, "depth_mm")
        start = self.pose if pose is None else (pose if isinstance(pose, Pose) else Pose(pose))
        pc = start._to_c()
        st = _ffi.FrameStats_c()
        status = _ffi.lib.ht_track_frame(h, depth, ctypes.byref(pc), ctypes.byref(st))
        self.last_stats = _stats_dict(st)
        self._check(status, "ht_track_frame")
        self.pose = Pose._from_c(pc)
        return self.pose.copy(), self.last_stats

    def initialize(self, depth_mm):
        """The hand's pose in one whole frame with no prior pose
        (ht_initialize()): returns (Pose, stats dict) and stores the pose in
        ``self.pose``. NoHandError when no hand-sized blob is in range."""
        h = self._handle()
        depth = check_depth(depth_mm, self.camera, "depth_mm")
        pc = _ffi.Pose_c()
        st = _ffi.InitStats_c()
        self._check(_ffi.lib.ht_initialize(h, depth, ctypes.byref(pc), ctypes.byref(st)),
                    "ht_initialize")
        self.pose = Pose._from_c(pc)
        return self.pose.copy(), {name: getattr(st, name) for name, _ in st._fields_}

    def track_sequence(self, sequence, init=None, frames=None, strict=False):
        """Tracks the frames of a Sequence (or folder) in order, as
        `httrack track` does: the first frame starts from `init`, else the
        ground truth's first pose, else ``self.pose``; a frame without hand,
        or one that cannot be read, keeps the previous pose. A frame that
        cannot be read gives a RuntimeWarning (its stats say why), or with
        ``strict=True`` raises the HandtrackError. Returns (poses (n, 26),
        keypoints (n, 21, 3), list of stats dicts, each with a "status"
        name)."""
        import warnings
        from ._io import Sequence

        seq = sequence if isinstance(sequence, Sequence) else Sequence(sequence)
        if seq.camera != self.camera:
            raise ValueError("the sequence's camera %r is not the tracker's %r"
                             % (seq.camera, self.camera))
        if init is not None:
            self.pose = Pose(init)
        elif seq.poses is not None and len(seq.poses):
            self.pose = Pose(seq.poses[0])
        n = len(seq) if frames is None else min(int(frames), len(seq))
        poses = np.empty((n, _ffi.POSE_DOF))
        kps = np.empty((n, _ffi.NUM_KEYPOINTS, 3))
        stats = []
        for i in range(n):
            try:
                depth = seq[i]
            except HandtrackError as e:  # a missing or damaged frame: skipped
                if strict:
                    raise
                warnings.warn("frame %d skipped: %s" % (i, e), RuntimeWarning, stacklevel=2)
                p, s = self.pose.copy(), dict(_stats_dict(_ffi.FrameStats_c()), status=e.name,
                                              error=e.message)
            else:
                try:
                    p, s = self.track(depth)
                    s = dict(s, status="HT_OK")
                except HandtrackError as e:
                    if e.status != _ffi.HT_ERR_NO_HAND:
                        raise
                    p, s = self.pose.copy(), dict(self.last_stats, status=e.name)
            poses[i] = p.as_array()
            kps[i] = self.keypoints(p)
            stats.append(s)
        return poses, kps, stats

    # ---- hand shape ---------------------------------------------------------

    def set_shape(self, shape):
        """Replaces the tracker's hand shape (checked); the next track()
        starts from the pose passed in, without the prediction."""
        h = self._handle()
        if not isinstance(shape, HandShape):
            raise TypeError("shape must be a handtrack.HandShape, got %s" % type(shape).__name__)
        self._check(_ffi.lib.ht_tracker_set_shape(h, ctypes.byref(shape._to_c())),
                    "ht_tracker_set_shape")
        self.shape = shape

    def calibrate(self, frames, poses, params=("scale", "palm", "lengths", "radii"),
                  **options):
        """Fits the hand shape to depth frames (a list of (height, width)
        uint16 arrays, or a (n, height, width) array) with their poses
        ((n, 26), e.g. tracked with the current shape), alternating pose
        and shape with the two-sided cost (ht_calibrate_shape()). params:
        which factors to fit ("scale", "palm", "lengths", "radii");
        options: ht_calibrate_options' rounds, max_evals, step, min_factor,
        max_factor. The tracker keeps the fitted shape. Returns (HandShape,
        poses (n, 26) re-fitted with it, stats dict)."""
        h = self._handle()
        depths = [check_depth(d, self.camera, "frames[%d]" % i) for i, d in enumerate(frames)]
        arr = np.require(poses_as_array(poses), np.float64, ["C_CONTIGUOUS", "WRITEABLE"]).copy()
        if arr.shape[0] != len(depths) or not depths:
            raise ValueError("%d frames and %d poses: give one pose per frame, at least one"
                             % (len(depths), arr.shape[0]))
        opt = _ffi.CalibrateOptions_c()
        _ffi.lib.ht_calibrate_options_default(ctypes.byref(opt))
        bits = 0
        for p in params:
            if p not in _ffi.CALIB_PARAMS:
                raise ValueError("params are %s, not %r" % (sorted(_ffi.CALIB_PARAMS), p))
            bits |= _ffi.CALIB_PARAMS[p]
        opt.params = bits
        for k, v in options.items():
            if k not in ("rounds", "max_evals", "step", "min_factor", "max_factor"):
                raise TypeError("calibrate() has no option %r" % k)
            setattr(opt, k, v)
        ptrs = (ctypes.POINTER(ctypes.c_uint16) * len(depths))(
            *[d.ctypes.data_as(ctypes.POINTER(ctypes.c_uint16)) for d in depths])
        shape_c = _ffi.HandShape_c()
        st = _ffi.CalibrateStats_c()
        self._check(_ffi.lib.ht_calibrate_shape(h, ptrs, len(depths), arr, ctypes.byref(opt),
                                                ctypes.byref(shape_c), ctypes.byref(st)),
                    "ht_calibrate_shape")
        self.shape = HandShape._from_c(shape_c)
        stats = {name: getattr(st, name) for name, _ in _ffi.CalibrateStats_c._fields_}
        return self.shape, arr, stats

    def __repr__(self):
        state = "closed" if self.closed else "cost=%s" % self.options["cost"]
        return "<handtrack.Tracker %dx%d %s>" % (self.camera.width, self.camera.height, state)


def distance_volume(points_mm, voxel_mm=2.0, margin_mm=30.0, **options):
    """The distance volume of a point cloud with the given voxel and margin,
    through a short-lived tracker (options: backend=, max_voxels=, ...).
    Returns DistanceVolume(dist_mm [z][y][x], origin_mm, voxel_mm)."""
    with Tracker(Camera.default(), voxel_mm=voxel_mm, margin_mm=margin_mm, **options) as t:
        return t.distance_volume(points_mm)
