"""ctypes declarations of every function in include/handtrack.h.

The one place that knows the C signatures (llvmlite's ``binding/ffi.py``):
structs mirror the header field for field, every function gets ``argtypes``
and ``restype``, and the tracker handle has its own pointer type so that it
cannot be mixed up with any other pointer. Arrays go in as
``np.ctypeslib.ndpointer`` (C-contiguous, exact dtype); the wrappers in the
other modules check and convert them first, so these checks are the last
line, not the error messages a user sees.
"""

import ctypes
from ctypes import (
    CFUNCTYPE,
    POINTER,
    Structure,
    c_char,
    c_char_p,
    c_double,
    c_int,
    c_size_t,
    c_uint,
    c_uint16,
    c_void_p,
)

import numpy as np

from ._libpath import load

lib, library_path = load()

POSE_DOF = 26
NUM_FINGERS = 5
NUM_KEYPOINTS = 21
MAX_IMAGE_SIDE = 8192

# ht_status values (include/handtrack.h, HT_STATUS_MAP); never renumbered.
HT_OK = 0
HT_ERR_INVALID_ARG = -1
HT_ERR_NO_MEMORY = -2
HT_ERR_IO = -3
HT_ERR_FORMAT = -4
HT_ERR_SIZE = -5
HT_ERR_NO_PLATFORM = -6
HT_ERR_OPENCL = -7
HT_ERR_RENDER = -8
HT_ERR_EMPTY = -9
HT_ERR_NO_HAND = -10
HT_ERR_INFEASIBLE = -11
HT_ERR_CALLBACK = -12
HT_ERR_STATE = -13
HT_ERR_UNSUPPORTED = -14

# enum ht_cost, ht_backend, ht_mds_mode, ht_mds_bounds
# the CLI's cost names: d1 and d2 are the paper's direction (data to model)
COSTS = {"f": 0, "f-trilinear": 0, "f-nearest": 1, "d1-model": 2, "d2-model": 3,
         "silhouette": 4, "fd": 5, "d1": 6, "d2": 7}
COST_NAMES = {0: "f", 1: "f-nearest", 2: "d1-model", 3: "d2-model", 4: "silhouette",
              5: "fd", 6: "d1", 7: "d2"}
BACKENDS = {"auto": 0, "opencl": 1, "c": 2}
BACKEND_NAMES = {v: k for k, v in BACKENDS.items()}
RENDERERS = {"osmesa": 0, "opencl": 1, "auto": 2, "egl": 3}
RENDERER_NAMES = {v: k for k, v in RENDERERS.items()}
MDS_MODES = {"sequential": 0, "speculative": 1}
MDS_BOUNDS = {"barrier": 0, "project": 1}

ERR_LEN = 4096


class Camera_c(Structure):
    _fields_ = [
        ("width", c_int),
        ("height", c_int),
        ("fx", c_double),
        ("fy", c_double),
        ("cx", c_double),
        ("cy", c_double),
    ]


class Pose_c(Structure):
    _fields_ = [("p", c_double * POSE_DOF)]


class HandShape_c(Structure):
    _fields_ = [
        ("scale", c_double),
        ("palm_width_mm", c_double),
        ("palm_length_mm", c_double),
        ("palm_thickness_mm", c_double),
        ("finger_base_mm", (c_double * 3) * NUM_FINGERS),
        ("finger_length_mm", (c_double * 3) * NUM_FINGERS),
        ("finger_radius_mm", (c_double * 4) * NUM_FINGERS),
    ]


class Options_c(Structure):
    _fields_ = [
        ("backend", c_int),
        ("opencl_device", c_char_p),
        ("cost", c_int),
        ("voxel_mm", c_double),
        ("margin_mm", c_double),
        ("max_voxels", c_size_t),
        ("depth_min_mm", c_double),
        ("depth_max_mm", c_double),
        ("max_batch", c_int),
        ("segment_margin_mm", c_double),
        ("roi_margin_mm", c_double),
        ("alternations", c_int),
        ("alternation_tol", c_double),
        ("step_shrink", c_double),
        ("both_orders", c_int),
        ("palm_step_mm", c_double),
        ("palm_step_rad", c_double),
        ("finger_step_rad", c_double),
        ("size_tol", c_double),
        ("max_evals_palm", c_int),
        ("max_evals_fingers", c_int),
        ("speculative", c_int),
        ("restarts", c_int),
        ("predict", c_int),
        ("fd_weight", c_double),
        ("fd_tau_mm", c_double),
        ("coverage_mm", c_double),
        ("reinit_below", c_double),
        ("renderer", c_int),
        ("segment_frame", c_int),
        ("size_tol_max", c_double),
        ("score_pixels", c_int),
        ("search_threads", c_int),
        ("contraction", c_double),
        ("reuse_points", c_int),
        ("palm_step_motion", c_double),
    ]


class VolumeInfo_c(Structure):
    _fields_ = [
        ("nx", c_int),
        ("ny", c_int),
        ("nz", c_int),
        ("origin_mm", c_double * 3),
        ("voxel_mm", c_double),
    ]


class FrameStats_c(Structure):
    _fields_ = [
        ("cost", c_double),
        ("observed_points", c_size_t),
        ("evaluations_palm", c_size_t),
        ("evaluations_fingers", c_size_t),
        ("iterations_palm", c_size_t),
        ("iterations_fingers", c_size_t),
        ("batches", c_size_t),
        ("time_segment_s", c_double),
        ("time_volume_s", c_double),
        ("time_render_s", c_double),
        ("time_cost_s", c_double),
        ("time_optimizer_s", c_double),
        ("time_total_s", c_double),
        ("coverage_data", c_double),
        ("coverage_model", c_double),
        ("reinitialized", c_int),
        ("pixel_step", c_int),
        ("palm_step_scale", c_double),
    ]


# int (*)(void *user, const double *x, size_t k, size_t n, double *f)
MdsBatchFn = CFUNCTYPE(c_int, c_void_p, POINTER(c_double), c_size_t, c_size_t, POINTER(c_double))


class MdsOptions_c(Structure):
    _fields_ = [
        ("mode", c_int),
        ("bounds", c_int),
        ("size_tol", c_double),
        ("f_tol", c_double),
        ("f_target", c_double),
        ("max_iterations", c_size_t),
        ("max_evaluations", c_size_t),
        ("max_restarts", c_size_t),
        ("mu", c_double),
        ("theta", c_double),
        ("reuse", c_int),
    ]


class MdsProblem_c(Structure):
    _fields_ = [
        ("n", c_size_t),
        ("fn", MdsBatchFn),
        ("user", c_void_p),
        ("lower", POINTER(c_double)),
        ("upper", POINTER(c_double)),
    ]


class MdsResult_c(Structure):
    _fields_ = [
        ("f_best", c_double),
        ("iterations", c_size_t),
        ("evaluations", c_size_t),
        ("batches", c_size_t),
        ("expansions", c_size_t),
        ("contractions", c_size_t),
        ("restarts", c_size_t),
        ("size_rel", c_double),
        ("stop", c_int),
        ("reused", c_size_t),
    ]


class DepthFormat_c(Structure):
    _fields_ = [
        ("encoding", c_int),
        ("scale_mm", c_double),
        ("min_mm", c_double),
        ("max_mm", c_double),
    ]


# enum ht_depth_encoding
DEPTH_ENCODINGS = {"gray16": 0, "nyu_rgb": 1}


class SegmentOptions_c(Structure):
    _fields_ = [
        ("depth_min_mm", c_double),
        ("depth_max_mm", c_double),
        ("step_mm", c_double),
        ("min_area_mm2", c_double),
        ("max_area_mm2", c_double),
        ("max_extent_mm", c_double),
        ("near_mm", c_double),
        ("merge_mm", c_double),
        ("forearm_keep_mm", c_double),
    ]


class SegmentInfo_c(Structure):
    _fields_ = [
        ("pixels", c_size_t),
        ("centroid_mm", c_double * 3),
        ("axis", c_double * 3),
        ("normal", c_double * 3),
        ("length_mm", c_double),
        ("wrist_mm", c_double),
        ("tip_mm", c_double * 3),
        ("forearm_pixels", c_size_t),
    ]


class InitStats_c(Structure):
    _fields_ = [
        ("hand_pixels", c_size_t),
        ("hypotheses", c_size_t),
        ("refined", c_size_t),
        ("cost", c_double),
        ("time_s", c_double),
    ]


class CalibrateOptions_c(Structure):
    _fields_ = [
        ("params", c_uint),
        ("rounds", c_int),
        ("max_evals", c_int),
        ("step", c_double),
        ("min_factor", c_double),
        ("max_factor", c_double),
    ]


class CalibrateStats_c(Structure):
    _fields_ = [
        ("cost_start", c_double),
        ("cost_end", c_double),
        ("evaluations", c_size_t),
        ("rounds", c_int),
        ("time_s", c_double),
    ]


# HT_CALIB_* bits
CALIB_PARAMS = {"scale": 1, "palm": 2, "lengths": 4, "radii": 8}


class Tracker_c(Structure):
    """Opaque ht_tracker; only TrackerPtr is ever used."""


TrackerPtr = POINTER(Tracker_c)


def _ndarg(dtype, ndim=None, nullable=False):
    """An ndpointer argtype; nullable ones also take None (NULL)."""
    base = np.ctypeslib.ndpointer(dtype=dtype, ndim=ndim, flags="C_CONTIGUOUS")
    if not nullable:
        return base

    def from_param(cls, obj):
        if obj is None:
            return None
        return base.from_param(obj)

    return type(base.__name__ + "_or_NULL", (base,), {"from_param": classmethod(from_param)})


_u16 = _ndarg(np.uint16)
_f32 = _ndarg(np.float32)
_f32_or_null = _ndarg(np.float32, nullable=True)
_f64 = _ndarg(np.float64)
_f64_or_null = _ndarg(np.float64, nullable=True)
_err = POINTER(c_char)  # a create_string_buffer(), or None
_path = c_char_p  # os.fsencode()d
_status = c_int

# name: (restype, argtypes)
_SIGNATURES = {
    "ht_status_string": (c_char_p, [c_int]),
    "ht_status_name": (c_char_p, [c_int]),
    "ht_version_string": (c_char_p, []),
    "ht_version_number": (c_uint, []),
    # camera
    "ht_camera_default": (None, [POINTER(Camera_c)]),
    "ht_camera_check": (_status, [POINTER(Camera_c), _err, c_size_t]),
    # pose
    "ht_pose_default": (None, [POINTER(Pose_c)]),
    "ht_pose_param_name": (c_char_p, [c_int]),
    "ht_pose_limits": (None, [POINTER(Pose_c), POINTER(Pose_c)]),
    # hand shape and keypoints
    "ht_hand_shape_default": (None, [POINTER(HandShape_c)]),
    "ht_hand_shape_read_json": (_status, [_path, POINTER(HandShape_c), _err, c_size_t]),
    "ht_hand_shape_check": (_status, [POINTER(HandShape_c), _err, c_size_t]),
    "ht_hand_shape_write_json": (_status, [_path, POINTER(HandShape_c), _err, c_size_t]),
    "ht_keypoint_name": (c_char_p, [c_int]),
    "ht_pose_keypoints": (_status, [POINTER(HandShape_c), POINTER(Pose_c), _f64]),
    # depth images and sequences on disk
    "ht_depth_png_size": (_status, [_path, POINTER(c_int), POINTER(c_int), _err, c_size_t]),
    "ht_depth_png_read": (_status, [_path, _u16, c_int, c_int, _err, c_size_t]),
    "ht_depth_png_write": (_status, [_path, _u16, c_int, c_int, _err, c_size_t]),
    "ht_depth_to_points": (
        _status,
        [POINTER(Camera_c), _u16, c_double, c_double, _f32_or_null, c_size_t, POINTER(c_size_t)],
    ),
    "ht_camera_read_json": (_status, [_path, POINTER(Camera_c), _err, c_size_t]),
    "ht_depth_format_default": (None, [POINTER(DepthFormat_c)]),
    "ht_depth_format_check": (_status, [POINTER(DepthFormat_c), _err, c_size_t]),
    "ht_depth_format_read_json": (_status, [_path, POINTER(DepthFormat_c), _err, c_size_t]),
    "ht_depth_read": (_status, [_path, POINTER(DepthFormat_c), _u16, c_int, c_int, _err,
                                c_size_t]),
    "ht_depth_size": (_status, [_path, POINTER(DepthFormat_c), POINTER(c_int), POINTER(c_int),
                                _err, c_size_t]),
    "ht_camera_preset": (_status, [c_char_p, POINTER(Camera_c), POINTER(DepthFormat_c), _err,
                                   c_size_t]),
    "ht_camera_preset_name": (c_char_p, [c_int]),
    "ht_depth_encoding_name": (c_char_p, [c_int]),
    "ht_segment_options_default": (None, [POINTER(SegmentOptions_c)]),
    "ht_segment_hand": (_status, [POINTER(Camera_c), _u16, POINTER(SegmentOptions_c), _u16,
                                  POINTER(SegmentInfo_c), _err, c_size_t]),
    "ht_depth_encoding_from_name": (_status, [c_char_p, POINTER(c_int)]),
    "ht_camera_write_json": (_status, [_path, POINTER(Camera_c), _err, c_size_t]),
    "ht_poses_csv_read": (
        _status,
        [_path, _f64_or_null, c_size_t, POINTER(c_size_t), _err, c_size_t],
    ),
    "ht_poses_csv_read_frames": (
        _status,
        [_path, _f64_or_null, c_size_t, POINTER(c_size_t), POINTER(c_size_t), _err, c_size_t],
    ),
    "ht_poses_csv_write": (_status, [_path, _f64, c_size_t, _err, c_size_t]),
    "ht_keypoints_csv_read": (
        _status,
        [_path, _f64_or_null, c_size_t, POINTER(c_size_t), _err, c_size_t],
    ),
    "ht_keypoints_csv_read_frames": (
        _status,
        [_path, _f64_or_null, c_size_t, POINTER(c_size_t), POINTER(c_size_t), _err, c_size_t],
    ),
    "ht_keypoints_csv_write": (_status, [_path, _f64, c_size_t, _err, c_size_t]),
    # tracker
    "ht_options_default": (None, [POINTER(Options_c)]),
    "ht_options_check": (_status, [POINTER(Options_c), _err, c_size_t]),
    "ht_tracker_create": (
        _status,
        [POINTER(Camera_c), POINTER(HandShape_c), POINTER(Options_c), POINTER(TrackerPtr)],
    ),
    "ht_tracker_destroy": (None, [TrackerPtr]),
    "ht_tracker_last_error": (c_char_p, [TrackerPtr]),
    "ht_tracker_device": (c_char_p, [TrackerPtr]),
    "ht_tracker_renderer": (c_char_p, [TrackerPtr]),
    "ht_tracker_renderer_note": (c_char_p, [TrackerPtr]),
    "ht_renderer_built": (c_int, [c_int]),
    "ht_render_depth": (_status, [TrackerPtr, _f64, c_size_t, _u16]),
    "ht_tracker_get_shape": (_status, [TrackerPtr, POINTER(HandShape_c)]),
    "ht_tracker_set_shape": (_status, [TrackerPtr, POINTER(HandShape_c)]),
    "ht_tracker_set_history": (_status, [TrackerPtr, POINTER(Pose_c), c_size_t]),
    # distance volume
    "ht_distance_volume": (
        _status,
        [TrackerPtr, _f32_or_null, c_size_t, POINTER(VolumeInfo_c), _f32_or_null, c_size_t],
    ),
    # multi-directional search
    "ht_mds_stop_name": (c_char_p, [c_int]),
    "ht_mds_options_default": (None, [POINTER(MdsOptions_c)]),
    "ht_mds_workspace_size": (c_size_t, [c_size_t, POINTER(MdsOptions_c)]),
    "ht_mds_minimize": (
        _status,
        [
            POINTER(MdsProblem_c),
            _f64,
            _f64,
            POINTER(MdsOptions_c),
            c_void_p,
            c_size_t,
            _f64,
            POINTER(MdsResult_c),
            _err,
            c_size_t,
        ],
    ),
    "ht_mds_minimize_simplex": (
        _status,
        [
            POINTER(MdsProblem_c),
            _f64,
            POINTER(MdsOptions_c),
            c_void_p,
            c_size_t,
            _f64,
            POINTER(MdsResult_c),
            _err,
            c_size_t,
        ],
    ),
    # tracking
    "ht_track_frame": (_status, [TrackerPtr, _u16, POINTER(Pose_c), POINTER(FrameStats_c)]),
    "ht_evaluate_costs": (
        _status,
        [TrackerPtr, _u16, _f64, c_size_t, _f64, POINTER(FrameStats_c)],
    ),
    "ht_initialize": (_status, [TrackerPtr, _u16, POINTER(Pose_c), POINTER(InitStats_c)]),
    # hand-size calibration
    "ht_calibrate_options_default": (None, [POINTER(CalibrateOptions_c)]),
    "ht_calibrate_shape": (
        _status,
        [TrackerPtr, POINTER(POINTER(c_uint16)), c_size_t, _f64, POINTER(CalibrateOptions_c),
         POINTER(HandShape_c), POINTER(CalibrateStats_c)],
    ),
}

# Entry points a library of the expected major version may lack (added
# during 0.x); the wrappers that need them say so when called.
OPTIONAL = frozenset(["ht_evaluate_costs", "ht_hand_shape_write_json", "ht_tracker_get_shape",
                      "ht_depth_format_default", "ht_depth_format_check",
                      "ht_depth_format_read_json", "ht_depth_read", "ht_depth_size",
                      "ht_camera_preset", "ht_camera_preset_name", "ht_depth_encoding_name",
                      "ht_depth_encoding_from_name", "ht_segment_options_default",
                      "ht_segment_hand", "ht_initialize",
                      "ht_tracker_set_shape", "ht_tracker_set_history",
                      "ht_calibrate_options_default",
                      "ht_calibrate_shape"])


def _declare():
    missing = []
    for name, (restype, argtypes) in _SIGNATURES.items():
        try:
            fn = getattr(lib, name)
        except AttributeError:
            if name in OPTIONAL:
                continue
            missing.append(name)
            continue
        fn.restype = restype
        fn.argtypes = argtypes
    if missing:
        raise ImportError(
            "%s lacks %s: it is older than this binding" % (library_path, ", ".join(missing))
        )


_declare()


def has(name):
    """Whether the loaded library exports the C function `name`."""
    return hasattr(lib, name)


def signatures():
    """The declared C function names (for the completeness test)."""
    return sorted(_SIGNATURES)


def err_buffer():
    return ctypes.create_string_buffer(ERR_LEN)


def text(b):
    """A C string (bytes or None) as str."""
    return "" if b is None else b.decode("utf-8", "replace")
