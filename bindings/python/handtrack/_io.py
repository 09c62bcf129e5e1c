"""The sequence format on disk.

A sequence folder holds camera.json, depth/000000.png ... (16-bit PNG, mm,
0 = no data; or .npy frames, or another unit or encoding that camera.json's
depth keys name: see DepthFormat) and, optionally, the ground truth
poses.csv (a header
"frame,palm_tx,...", one row of 26 values per frame) and keypoints.csv
("frame,wrist_x,...", 63 values per frame). A tracking result folder holds
poses.csv and keypoints.csv in the same format.
"""

import ctypes
import os
import re
import warnings

import numpy as np

from . import _ffi
from ._errors import check
from ._types import Camera, Pose, check_depth_any, fspath, poses_as_array, as_float_array


def depth_png_size(path):
    """(width, height) from the PNG header."""
    w, h = ctypes.c_int(0), ctypes.c_int(0)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_depth_png_size(fspath(path), ctypes.byref(w), ctypes.byref(h), err,
                                     len(err)), err, "ht_depth_png_size")
    return w.value, h.value


def read_depth_png(path, camera=None):
    """A 16-bit depth PNG as a (height, width) uint16 array in mm. With a
    camera, the file's size must match it."""
    w, h = depth_png_size(path)
    if camera is not None:
        w, h = camera.width, camera.height
    out = np.empty((h, w), dtype=np.uint16)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_depth_png_read(fspath(path), out, w, h, err, len(err)), err,
          "ht_depth_png_read")
    return out


class DepthFormat:
    """How depth is stored (ht_depth_format): ``encoding`` ("gray16": 16-bit
    grayscale PNG or .npy; "nyu_rgb": 8-bit RGB PNG, depth = 256 G + B),
    ``scale_mm`` (mm per stored unit; 0.125 for RealSense SR300/SR305 raw
    frames, 1000 for .npy in metres), ``min_mm``/``max_mm`` (the sensor's
    range, 0 = not given). ``DepthFormat.read_json(camera_json)`` reads
    camera.json's optional depth keys."""

    def __init__(self, encoding="gray16", scale_mm=1.0, min_mm=0.0, max_mm=0.0):
        if encoding not in _ffi.DEPTH_ENCODINGS:
            raise ValueError("encoding is one of %s, not %r" % (sorted(_ffi.DEPTH_ENCODINGS),
                                                                 encoding))
        self.encoding = encoding
        self.scale_mm = float(scale_mm)
        self.min_mm = float(min_mm)
        self.max_mm = float(max_mm)

    def _to_c(self):
        c = _ffi.DepthFormat_c()
        c.encoding = _ffi.DEPTH_ENCODINGS[self.encoding]
        c.scale_mm, c.min_mm, c.max_mm = self.scale_mm, self.min_mm, self.max_mm
        return c

    @classmethod
    def _from_c(cls, c):
        names = {v: k for k, v in _ffi.DEPTH_ENCODINGS.items()}
        return cls(names[c.encoding], c.scale_mm, c.min_mm, c.max_mm)

    def check(self):
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_depth_format_check(ctypes.byref(self._to_c()), err, len(err)), err,
              "ht_depth_format_check")
        return self

    @classmethod
    def read_json(cls, path):
        c = cls()._to_c()
        err = _ffi.err_buffer()
        check(_ffi.lib.ht_depth_format_read_json(fspath(path), ctypes.byref(c), err, len(err)),
              err, "ht_depth_format_read_json")
        return cls._from_c(c)

    def __eq__(self, other):
        return isinstance(other, DepthFormat) and vars(self) == vars(other)

    def __repr__(self):
        return "DepthFormat(%r, scale_mm=%g, min_mm=%g, max_mm=%g)" % (
            self.encoding, self.scale_mm, self.min_mm, self.max_mm)


CAMERA_PRESETS = tuple(
    _ffi.text(_ffi.lib.ht_camera_preset_name(i)) for i in range(64)
    if _ffi.has("ht_camera_preset_name") and _ffi.lib.ht_camera_preset_name(i))


def camera_preset(name):
    """A sensor's (Camera, DepthFormat): one of CAMERA_PRESETS (kinect1,
    sr300, sr305, qvga, paper; sources in src/depth_format.c)."""
    cam, fmt = _ffi.Camera_c(), _ffi.DepthFormat_c()
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_camera_preset(str(name).encode(), ctypes.byref(cam), ctypes.byref(fmt),
                                    err, len(err)), err, "ht_camera_preset")
    return Camera._from_c(cam), DepthFormat._from_c(fmt)


def depth_size(path, depth_format=None):
    """(width, height) of a depth frame (.png or .npy) from its header."""
    fmt = (depth_format or DepthFormat())._to_c()
    w, h = ctypes.c_int(0), ctypes.c_int(0)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_depth_size(fspath(path), ctypes.byref(fmt), ctypes.byref(w),
                                 ctypes.byref(h), err, len(err)), err, "ht_depth_size")
    return w.value, h.value


def read_depth(path, camera=None, depth_format=None):
    """A depth frame as stored (.npy, else a PNG of the format's encoding),
    as a (height, width) uint16 array in mm: each value times scale_mm,
    rounded; 0, negative, NaN and infinite values are 0 (no data). With a
    camera, the frame's size must match it."""
    fmt = depth_format or DepthFormat()
    if camera is not None:
        w, h = camera.width, camera.height
    else:
        w, h = depth_size(path, fmt)
    out = np.empty((h, w), dtype=np.uint16)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_depth_read(fspath(path), ctypes.byref(fmt._to_c()), out, w, h, err,
                                 len(err)), err, "ht_depth_read")
    return out


def segment_hand(camera, depth_mm, **options):
    """The hand in a whole frame (ht_segment_hand()): returns (hand depth,
    (height, width) uint16 mm, 0 off the hand; info dict: pixels,
    centroid_mm, axis (wrist to tip), normal, length_mm, wrist_mm, tip_mm,
    forearm_pixels: the blob's pixels cut off past the wrist).
    options: ht_segment_options' fields by name (depth_min_mm=, ...)."""
    from ._types import check_depth

    depth = check_depth(depth_mm, camera, "depth_mm")
    o = _ffi.SegmentOptions_c()
    _ffi.lib.ht_segment_options_default(ctypes.byref(o))
    for k, v in options.items():
        if k not in dict(_ffi.SegmentOptions_c._fields_):
            raise TypeError("segment_hand() has no option %r" % k)
        setattr(o, k, float(v))
    out = np.zeros_like(depth)
    info = _ffi.SegmentInfo_c()
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_segment_hand(ctypes.byref(camera._to_c()), depth, ctypes.byref(o), out,
                                   ctypes.byref(info), err, len(err)), err, "ht_segment_hand")
    d = {"pixels": int(info.pixels), "length_mm": info.length_mm, "wrist_mm": info.wrist_mm,
         "forearm_pixels": int(info.forearm_pixels)}
    for k in ("centroid_mm", "axis", "normal", "tip_mm"):
        d[k] = np.array(getattr(info, k)[:])
    return out, d


def write_depth_png(path, depth_mm):
    depth = check_depth_any(depth_mm, "depth_mm")
    h, w = depth.shape
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_depth_png_write(fspath(path), depth, w, h, err, len(err)), err,
          "ht_depth_png_write")


def read_camera_json(path):
    return Camera.read_json(path)


def write_camera_json(path, camera):
    camera.write_json(path)


def _read_rows(fn, name, path, width, first_frame=None):
    """Rows of a CSV through fn; first_frame: a c_size_t for the *_frames
    readers (frames from any first frame), None for the strict ones."""
    count = ctypes.c_size_t(0)
    err = _ffi.err_buffer()
    extra = (ctypes.byref(first_frame),) if first_frame is not None else ()
    check(fn(fspath(path), None, 0, ctypes.byref(count), *extra, err, len(err)), err, name)
    out = np.empty((count.value, width), dtype=np.float64)
    if count.value:
        check(fn(fspath(path), out, count.value, ctypes.byref(count), *extra, err, len(err)),
              err, name)
    return out


def read_poses_csv(path, with_first_frame=False):
    """poses.csv as an (n, 26) float64 array (row i = frame i). A file
    whose frames start later (`httrack track --frames A:B` writes frames
    A..B-1) is an error unless with_first_frame, which returns (A, array):
    row i is then frame A + i."""
    if not with_first_frame:
        return _read_rows(_ffi.lib.ht_poses_csv_read, "ht_poses_csv_read", path, _ffi.POSE_DOF)
    first = ctypes.c_size_t(0)
    rows = _read_rows(_ffi.lib.ht_poses_csv_read_frames, "ht_poses_csv_read_frames", path,
                      _ffi.POSE_DOF, first)
    return first.value, rows


def write_poses_csv(path, poses):
    """poses: Poses or an (n, 26) array. Values round-trip exactly (%.17g)."""
    arr = poses_as_array(poses)
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_poses_csv_write(fspath(path), arr, arr.shape[0], err, len(err)), err,
          "ht_poses_csv_write")


def read_keypoints_csv(path, with_first_frame=False):
    """keypoints.csv as an (n, 21, 3) float64 array in mm; with_first_frame
    as for read_poses_csv: (first frame, array)."""
    if not with_first_frame:
        rows = _read_rows(_ffi.lib.ht_keypoints_csv_read, "ht_keypoints_csv_read", path,
                          _ffi.NUM_KEYPOINTS * 3)
        return rows.reshape(-1, _ffi.NUM_KEYPOINTS, 3)
    first = ctypes.c_size_t(0)
    rows = _read_rows(_ffi.lib.ht_keypoints_csv_read_frames, "ht_keypoints_csv_read_frames",
                      path, _ffi.NUM_KEYPOINTS * 3, first)
    return first.value, rows.reshape(-1, _ffi.NUM_KEYPOINTS, 3)


def write_keypoints_csv(path, keypoints_mm):
    """keypoints_mm: (n, 21, 3) or (n, 63)."""
    arr = np.asarray(keypoints_mm)
    if arr.ndim == 3:
        arr = arr.reshape(arr.shape[0], -1)
    arr = as_float_array(arr, "keypoints_mm", shape=(None, _ffi.NUM_KEYPOINTS * 3))
    err = _ffi.err_buffer()
    check(_ffi.lib.ht_keypoints_csv_write(fspath(path), arr, arr.shape[0], err, len(err)), err,
          "ht_keypoints_csv_write")


_FRAME_NAME = re.compile(r"^([0-9]+)\.(png|npy)$")


class Sequence:
    """A sequence folder: ``len(seq)`` frames, ``seq[i]`` the depth image of
    frame i (uint16 mm, (height, width)), ``seq.camera``, ``seq.depth_format``
    (camera.json's depth keys), and the ground truth ``seq.poses`` ((n, 26)
    or None) and ``seq.keypoints`` ((n, 21, 3) or None). Frame i is
    depth/{i:06d}.png or .npy, read on access; the frame count is the
    largest number present + 1, as for `httrack track`; ``seq.missing``
    counts the numbers below it with no file (said once, in a warning) and
    ``seq.has_frame(i)`` tells them apart. ``camera``: a
    preset's name (then camera.json is not needed) or a Camera over the
    folder's; ``depth_format``: a DepthFormat over camera.json's."""

    def __init__(self, folder, camera=None, depth_format=None):
        self.folder = os.fspath(folder)
        cam_json = os.path.join(self.folder, "camera.json")
        if isinstance(camera, str):
            self.camera, self.depth_format = camera_preset(camera)
        else:
            self.camera = camera if camera is not None else Camera.read_json(cam_json)
            self.depth_format = (DepthFormat.read_json(cam_json) if os.path.exists(cam_json)
                                 else DepthFormat())
        if depth_format is not None:
            self.depth_format = depth_format
        self.depth_format.check()
        ddir = os.path.join(self.folder, "depth")
        if not os.path.isdir(ddir):
            raise FileNotFoundError("%s has no depth/ folder" % self.folder)
        # As `httrack track` numbers them: by file name, 000000.png on; the
        # count is the largest number + 1, so a file missing in the middle
        # is a missing frame (an error when read), not a shift of the rest.
        found = {}
        for m in map(_FRAME_NAME.match, os.listdir(ddir)):
            if m and int(m.group(1)) <= 9999999:
                k = int(m.group(1))
                if k in found and found[k] != m.group(2):
                    raise ValueError("%s holds both %06d.png and %06d.npy: one file a frame"
                                     % (ddir, k, k))
                found[k] = m.group(2)
        if not found:
            raise FileNotFoundError("%s has no numbered depth frames (000000.png or .npy, ...)"
                                    % ddir)
        self._found = found
        self._count = max(found) + 1
        #: frame numbers below len(seq) with no depth file: a stray
        #: depth/999999.png beside 6 frames makes 999,994 of them, said
        #: once in a warning (as `httrack track` says it in one line)
        self.missing = self._count - len(found)
        if self.missing:
            gaps = (i for i in range(self._count) if i not in found)
            first = next(gaps)
            last = first
            for last in gaps:
                pass
            where = ("frame %06d" % first if self.missing == 1 else
                     "between %06d and %06d" % (first, last))
            warnings.warn("%s: %s of the %s frames have no depth file (%s)" % (
                ddir, format(self.missing, ","), format(self._count, ","), where), stacklevel=2)
        p = os.path.join(self.folder, "poses.csv")
        k = os.path.join(self.folder, "keypoints.csv")
        self.poses = read_poses_csv(p) if os.path.exists(p) else None
        self.keypoints = read_keypoints_csv(k) if os.path.exists(k) else None

    def __len__(self):
        return self._count

    @property
    def frame_names(self):
        """The depth file name of each frame, present or not ("000003.png")."""
        return [self._name(i) for i in range(self._count)]

    def _name(self, i):
        return "%06d.%s" % (i, self._found.get(i, "png"))

    def has_frame(self, i):
        """Whether frame i has a depth file (see ``missing``)."""
        return (i % self._count if -self._count <= i < self._count else -1) in self._found

    def depth_path(self, i):
        if not -self._count <= i < self._count:
            raise IndexError("frame %d of a %d-frame sequence" % (i, self._count))
        return os.path.join(self.folder, "depth", self._name(i % self._count))

    def __getitem__(self, i):
        if not -len(self) <= i < len(self):
            raise IndexError("frame %d of a %d-frame sequence" % (i, len(self)))
        return read_depth(self.depth_path(i % len(self)), self.camera, self.depth_format)

    def __iter__(self):
        for i in range(len(self)):
            yield self[i]

    def pose(self, i):
        """Ground-truth Pose of frame i (poses.csv required)."""
        if self.poses is None:
            raise LookupError("%s has no poses.csv" % self.folder)
        if not -len(self.poses) <= i < len(self.poses):
            raise LookupError("%s/poses.csv has %d poses%s: none for frame %d" % (
                self.folder, len(self.poses), " (a header only)" if not len(self.poses) else "",
                i))
        return Pose(self.poses[i])

    @staticmethod
    def write(folder, camera, depths, poses=None, keypoints=None):
        """Writes a sequence folder (created if needed): camera.json,
        depth/NNNNNN.png for each image of `depths`, and the optional
        poses.csv and keypoints.csv. Returns the Sequence."""
        folder = os.fspath(folder)
        os.makedirs(os.path.join(folder, "depth"), exist_ok=True)
        camera.write_json(os.path.join(folder, "camera.json"))
        for i, d in enumerate(depths):
            write_depth_png(os.path.join(folder, "depth", "%06d.png" % i), d)
        if poses is not None:
            write_poses_csv(os.path.join(folder, "poses.csv"), poses)
        if keypoints is not None:
            write_keypoints_csv(os.path.join(folder, "keypoints.csv"), keypoints)
        return Sequence(folder)

    def __repr__(self):
        return "Sequence(%r: %d frames, %dx%d%s)" % (
            self.folder, len(self), self.camera.width, self.camera.height,
            ", ground truth" if self.poses is not None else "")


def write_results(folder, poses, keypoints_mm):
    """A tracking result folder as `httrack track` writes it (poses.csv and
    keypoints.csv)."""
    folder = os.fspath(folder)
    os.makedirs(folder, exist_ok=True)
    write_poses_csv(os.path.join(folder, "poses.csv"), poses)
    write_keypoints_csv(os.path.join(folder, "keypoints.csv"), keypoints_mm)
