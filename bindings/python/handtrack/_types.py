"""Value types: Camera, Pose, HandShape, and the array checks."""

import ctypes
import os

import numpy as np

from . import _ffi
from ._errors import check

PARAM_NAMES = tuple(_ffi.text(_ffi.lib.ht_pose_param_name(i)) for i in range(_ffi.POSE_DOF))
KEYPOINT_NAMES = tuple(
    _ffi.text(_ffi.lib.ht_keypoint_name(i)) for i in range(_ffi.NUM_KEYPOINTS)
)
_PARAM_INDEX = {n: i for i, n in enumerate(PARAM_NAMES)}


# ---- array checks ----------------------------------------------------------


def as_float_array(a, what, dtype=np.float64, shape=None):
    """A real-valued input as a C-contiguous array of dtype (a copy when needed).

    shape: a tuple where None matches any length; a mismatch is a ValueError
    naming what was expected.
    """
    arr = np.asarray(a)
    if arr.dtype.kind not in "biuf":
        raise ValueError("%s must be real numbers, got dtype %s" % (what, arr.dtype))
    arr = np.require(arr, dtype=dtype, requirements=["C_CONTIGUOUS", "ALIGNED"])
    if shape is not None:
        ok = arr.ndim == len(shape) and all(w is None or w == s for w, s in zip(shape, arr.shape))
        if not ok:
            want = "(" + ", ".join("N" if w is None else str(w) for w in shape) + ")"
            raise ValueError("%s must have shape %s, got %s" % (what, want, arr.shape))
    return arr


def check_depth(depth, camera, what="depth"):
    """A depth image must be uint16 mm, C-contiguous, (height, width) of the camera.

    It is not copied or converted: a float image in metres cast to uint16
    silently would be all zeros, and a per-frame copy would hide a cost.
    """
    if not isinstance(depth, np.ndarray):
        raise ValueError("%s must be a numpy uint16 array of shape (%d, %d), got %s"
                         % (what, camera.height, camera.width, type(depth).__name__))
    if depth.dtype != np.uint16:
        raise ValueError("%s must have dtype uint16 (millimetres), got %s" % (what, depth.dtype))
    if depth.shape != (camera.height, camera.width):
        raise ValueError("%s must have shape (height, width) = (%d, %d) as the camera says, got %s"
                         % (what, camera.height, camera.width, depth.shape))
    if not depth.flags.c_contiguous or not depth.flags.aligned:
        raise ValueError("%s must be C-contiguous (use np.ascontiguousarray)" % what)
    return depth


def check_depth_any(depth, what="depth"):
    """A 2-D uint16 C-contiguous image of any size (for writing PNGs)."""
    if not isinstance(depth, np.ndarray) or depth.dtype != np.uint16 or depth.ndim != 2:
        raise ValueError("%s must be a 2-D numpy uint16 array (millimetres), got %s"
                         % (what, _describe(depth)))
    if not depth.flags.c_contiguous or not depth.flags.aligned:
        raise ValueError("%s must be C-contiguous (use np.ascontiguousarray)" % what)
    return depth


def _describe(a):
    if isinstance(a, np.ndarray):
        return "%s array of shape %s" % (a.dtype, a.shape)
    return type(a).__name__


def fspath(path):
    return os.fsencode(os.fspath(path))


# ---- Camera ----------------------------------------------------------------


class Camera:
    """Pinhole intrinsics in pixels (ht_camera): width, height, fx, fy, cx, cy.

    Camera frame: x right, y down, z forward, mm; pixel (u, v) back-projects
    to X = (u - cx) Z / fx, Y = (v - cy) Z / fy.
    """

    __slots__ = ("width", "height", "fx", "fy", "cx", "cy")

    def __init__(self, width=320, height=240, fx=285.0, fy=285.0, cx=160.0, cy=120.0):
        self.width = int(width)
        self.height = int(height)
        self.fx = float(fx)
        self.fy = float(fy)
        self.cx = float(cx)
        self.cy = float(cy)

    @classmethod
    def default(cls):
        """The paper's benchmark camera (ht_camera_default)."""
        c = _ffi.Camera_c()
        _ffi.lib.ht_camera_default(ctypes.byref(c))
        return cls._from_c(c)

    @classmethod
    def _from_c(cls, c):
        return cls(c.width, c.height, c.fx, c.fy, c.cx, c.cy)

    def _to_c(self):
        return _ffi.Camera_c(self.width, self.height, self.fx, self.fy, self.cx, self.cy)

    def check(self):
        """Raises InvalidArgumentError (a ValueError) if the library rejects it."""
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_camera_check(ctypes.byref(self._to_c()), err, len(err)), err,
              "ht_camera_check")
        return self

    @property
    def shape(self):
        """(height, width): the shape of this camera's depth arrays."""
        return (self.height, self.width)

    @classmethod
    def read_json(cls, path):
        c = _ffi.Camera_c()
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_camera_read_json(fspath(path), ctypes.byref(c), err, len(err)), err,
              "ht_camera_read_json")
        return cls._from_c(c)

    def write_json(self, path):
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_camera_write_json(fspath(path), ctypes.byref(self._to_c()), err,
                                            len(err)), err, "ht_camera_write_json")

    def depth_to_points(self, depth_mm, min_mm=0.0, max_mm=0.0):
        """Back-projects the pixels with min_mm <= depth <= max_mm (max_mm <= 0:
        no upper limit; 0 = no data is always skipped): (N, 3) float32, camera mm,
        in row-major pixel order."""
        depth = check_depth(depth_mm, self, "depth_mm")
        cam = self._to_c()
        count = ctypes.c_size_t(0)
        st = _ffi.lib.ht_depth_to_points(ctypes.byref(cam), depth, float(min_mm), float(max_mm),
                                         None, 0, ctypes.byref(count))
        check(st, "camera %r or depth range [%g, %g] rejected" % (self, min_mm, max_mm),
              "ht_depth_to_points")
        pts = np.empty((count.value, 3), dtype=np.float32)
        if count.value:
            st = _ffi.lib.ht_depth_to_points(ctypes.byref(cam), depth, float(min_mm),
                                             float(max_mm), pts, count.value,
                                             ctypes.byref(count))
            check(st, None, "ht_depth_to_points")
        return pts

    def __eq__(self, other):
        if not isinstance(other, Camera):
            return NotImplemented
        return all(getattr(self, k) == getattr(other, k) for k in self.__slots__)

    def __repr__(self):
        return "Camera(width=%d, height=%d, fx=%r, fy=%r, cx=%r, cy=%r)" % (
            self.width, self.height, self.fx, self.fy, self.cx, self.cy)


# ---- Pose ------------------------------------------------------------------


class Pose:
    """The 26 pose parameters (ht_pose), with named access.

    ``pose.palm_tz`` (mm), ``pose.middle_pip_flex`` (rad), ``pose["index_mcp_abd"]``
    and ``pose[16]`` all work; the names are ht_pose_param_name()'s, listed in
    ``Pose.names``. ``as_array()`` / ``Pose.from_array()`` convert to and from
    a (26,) float64 array.
    """

    __slots__ = ("_p",)
    names = PARAM_NAMES
    DOF = _ffi.POSE_DOF

    def __init__(self, values=None, **params):
        if values is None:
            self._p = Pose.default()._p if _DEFAULT is None else _DEFAULT.copy()
        else:
            if isinstance(values, Pose):
                values = values._p
            self._p = as_float_array(values, "pose values", shape=(_ffi.POSE_DOF,)).copy()
        for k, v in params.items():
            self[k] = v

    @classmethod
    def default(cls):
        """Palm at (0, 0, 450) mm, rest orientation, fingers straight."""
        c = _ffi.Pose_c()
        _ffi.lib.ht_pose_default(ctypes.byref(c))
        p = cls.__new__(cls)
        p._p = np.array(c.p[:], dtype=np.float64)
        return p

    @classmethod
    def from_array(cls, a):
        return cls(a)

    def as_array(self):
        """A (26,) float64 copy."""
        return self._p.copy()

    def __array__(self, dtype=None, copy=None):
        return self._p.astype(dtype) if dtype is not None else self._p.copy()

    def copy(self):
        return Pose(self._p)

    @staticmethod
    def limits():
        """(lower, upper): (26,) arrays of the joint limits; palm translations
        are +-inf, palm rotations +-pi."""
        lo, hi = _ffi.Pose_c(), _ffi.Pose_c()
        _ffi.lib.ht_pose_limits(ctypes.byref(lo), ctypes.byref(hi))
        return np.array(lo.p[:]), np.array(hi.p[:])

    def within_limits(self):
        lo, hi = Pose.limits()
        return bool(np.all((self._p >= lo) & (self._p <= hi)))

    def _to_c(self):
        c = _ffi.Pose_c()
        c.p[:] = self._p.tolist()
        return c

    @classmethod
    def _from_c(cls, c):
        p = cls.__new__(cls)
        p._p = np.array(c.p[:], dtype=np.float64)
        return p

    @staticmethod
    def index(name):
        try:
            return _PARAM_INDEX[name]
        except KeyError:
            raise KeyError("no pose parameter %r; the names are Pose.names" % (name,)) from None

    def __getitem__(self, key):
        if isinstance(key, str):
            key = Pose.index(key)
        return float(self._p[key]) if isinstance(key, (int, np.integer)) else self._p[key].copy()

    def __setitem__(self, key, value):
        if isinstance(key, str):
            key = Pose.index(key)
        self._p[key] = value

    def __len__(self):
        return _ffi.POSE_DOF

    def __iter__(self):
        return iter(self._p.tolist())

    def items(self):
        return zip(PARAM_NAMES, self._p.tolist())

    def __eq__(self, other):
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(np.array_equal(self._p, other._p))

    def __repr__(self):
        return "Pose(%s)" % ", ".join("%s=%.6g" % kv for kv in self.items())


def _param_property(i, name):
    unit = "mm" if name.startswith("palm_t") else "rad"

    def get(self):
        return float(self._p[i])

    def set(self, v):
        self._p[i] = float(v)

    return property(get, set, doc="pose parameter %d, %s (%s)" % (i, name, unit))


for _i, _n in enumerate(PARAM_NAMES):
    setattr(Pose, _n, _param_property(_i, _n))
del _i, _n

_DEFAULT = None
_DEFAULT = Pose.default()._p


def poses_as_array(poses, what="poses"):
    """One Pose, a list of Poses, or an array (26,) / (k, 26) -> (k, 26) float64."""
    if isinstance(poses, Pose):
        return poses._p.reshape(1, -1).copy()
    if isinstance(poses, (list, tuple)) and poses and isinstance(poses[0], Pose):
        return np.stack([p._p for p in poses])
    arr = np.asarray(poses)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    arr = as_float_array(arr, what, shape=(None, _ffi.POSE_DOF))
    if arr.shape[0] == 0:
        raise ValueError("%s is empty: give at least one pose" % what)
    return arr


# ---- HandShape -------------------------------------------------------------


class HandShape:
    """Dimensions of the quadric hand model (ht_hand_shape), mm before `scale`.

    finger_base_mm (5, 3), finger_length_mm (5, 3) and finger_radius_mm
    (5, 4) are arrays in the finger order thumb, index, middle, ring, little.
    """

    _SCALARS = ("scale", "palm_width_mm", "palm_length_mm", "palm_thickness_mm")
    _ARRAYS = {"finger_base_mm": 3, "finger_length_mm": 3, "finger_radius_mm": 4}

    def __init__(self, **fields):
        base = HandShape._from_c(_default_shape_c())
        for k in self._SCALARS:
            setattr(self, k, getattr(base, k))
        for k in self._ARRAYS:
            setattr(self, k, getattr(base, k))
        for k, v in fields.items():
            if k in self._SCALARS:
                setattr(self, k, float(v))
            elif k in self._ARRAYS:
                setattr(self, k, as_float_array(v, k, shape=(_ffi.NUM_FINGERS, self._ARRAYS[k])).copy())
            else:
                raise TypeError("HandShape has no field %r" % k)

    @classmethod
    def default(cls):
        return cls()

    @classmethod
    def read_json(cls, path):
        """A hand-shape JSON file over the default hand (keys not in it keep
        the default)."""
        c = _default_shape_c()
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_hand_shape_read_json(fspath(path), ctypes.byref(c), err, len(err)), err,
              "ht_hand_shape_read_json")
        return cls._from_c(c)

    @classmethod
    def _from_c(cls, c):
        s = cls.__new__(cls)
        for k in cls._SCALARS:
            setattr(s, k, float(getattr(c, k)))
        for k, m in cls._ARRAYS.items():
            setattr(s, k, np.array([list(row) for row in getattr(c, k)], dtype=np.float64))
        return s

    def _to_c(self):
        c = _ffi.HandShape_c()
        for k in self._SCALARS:
            setattr(c, k, float(getattr(self, k)))
        for k, m in self._ARRAYS.items():
            a = as_float_array(getattr(self, k), k, shape=(_ffi.NUM_FINGERS, m))
            dst = getattr(c, k)
            for f in range(_ffi.NUM_FINGERS):
                dst[f][:] = a[f].tolist()
        return c

    def check(self):
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_hand_shape_check(ctypes.byref(self._to_c()), err, len(err)), err,
              "ht_hand_shape_check")
        return self

    def write_json(self, path):
        """Writes every field in the format read_json() reads (bit for bit)."""
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_hand_shape_write_json(fspath(path), ctypes.byref(self._to_c()), err,
                                                len(err)), err, "ht_hand_shape_write_json")

    def __eq__(self, other):
        if not isinstance(other, HandShape):
            return NotImplemented
        return (all(getattr(self, k) == getattr(other, k) for k in self._SCALARS) and
                all(np.array_equal(getattr(self, k), getattr(other, k)) for k in self._ARRAYS))

    def __repr__(self):
        return "HandShape(scale=%g, palm %gx%gx%g mm)" % (
            self.scale, self.palm_width_mm, self.palm_length_mm, self.palm_thickness_mm)


def _default_shape_c():
    c = _ffi.HandShape_c()
    _ffi.lib.ht_hand_shape_default(ctypes.byref(c))
    return c


def keypoints(pose, shape=None):
    """The 21 keypoints of a pose: (21, 3) float64, camera mm, in the order
    of ``KEYPOINT_NAMES``; shape None means the default hand."""
    p = pose if isinstance(pose, Pose) else Pose(pose)
    out = np.empty(_ffi.NUM_KEYPOINTS * 3, dtype=np.float64)
    sc = None if shape is None else ctypes.byref(shape._to_c())
    st = _ffi.lib.ht_pose_keypoints(sc, ctypes.byref(p._to_c()), out)
    check(st, "pose or hand shape rejected (parameters must be finite)", "ht_pose_keypoints")
    return out.reshape(_ffi.NUM_KEYPOINTS, 3)
