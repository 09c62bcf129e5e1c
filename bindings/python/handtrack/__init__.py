"""handtrack: Python binding of libhandtrack (ctypes, numpy in and out).

Model-based tracking of a 26-DOF hand in depth images, after Ben-Henia &
Bouakaz, "A new depth-based function for 3D hand motion tracking". Units:
mm and radians; camera frame x right, y down, z forward; depth images are
(height, width) uint16 mm with 0 = no data.

The shared library is found through $HANDTRACK_LIBRARY, then a copy in this
package's folder, then the system loader (see handtrack._libpath).
"""

from ._version import __version__
from . import _ffi

library_path = _ffi.library_path


def library_version():
    """The loaded library's ht_version_string(), e.g. "0.1.0"."""
    return _ffi.text(_ffi.lib.ht_version_string())


def _check_version():
    expected_major = int(__version__.split(".")[0])
    number = int(_ffi.lib.ht_version_number())
    if number // 10000 != expected_major:
        raise ImportError(
            "%s is libhandtrack %s (major %d); this handtrack package %s needs major %d"
            % (library_path, library_version(), number // 10000, __version__, expected_major))


_check_version()

from ._errors import (  # noqa: E402
    HandtrackError,
    InvalidArgumentError,
    NoHandError,
    status_name,
    status_string,
)
from ._libpath import LibraryNotFoundError  # noqa: E402
from ._types import KEYPOINT_NAMES, PARAM_NAMES, Camera, HandShape, Pose, keypoints  # noqa: E402
from ._tracker import (  # noqa: E402
    DistanceVolume,
    Tracker,
    default_options,
    distance_volume,
    renderers_built,
)
from ._mds import MdsResult, minimize_mds, minimize_mds_simplex  # noqa: E402
from ._io import (  # noqa: E402
    CAMERA_PRESETS,
    DepthFormat,
    Sequence,
    camera_preset,
    depth_size,
    read_depth,
    segment_hand,
    depth_png_size,
    read_camera_json,
    read_depth_png,
    read_keypoints_csv,
    read_poses_csv,
    write_camera_json,
    write_depth_png,
    write_keypoints_csv,
    write_poses_csv,
    write_results,
)

POSE_DOF = _ffi.POSE_DOF
NUM_KEYPOINTS = _ffi.NUM_KEYPOINTS

__all__ = [
    "Camera", "Pose", "HandShape", "Tracker", "Sequence", "DistanceVolume", "MdsResult",
    "HandtrackError", "InvalidArgumentError", "NoHandError", "LibraryNotFoundError",
    "keypoints", "distance_volume", "renderers_built", "minimize_mds", "minimize_mds_simplex", "default_options",
    "read_depth_png", "write_depth_png", "depth_png_size", "read_camera_json",
    "DepthFormat", "CAMERA_PRESETS", "camera_preset", "depth_size", "read_depth",
    "segment_hand",
    "write_camera_json", "read_poses_csv", "write_poses_csv", "read_keypoints_csv",
    "write_keypoints_csv", "write_results", "status_name", "status_string",
    "library_version", "library_path", "PARAM_NAMES", "KEYPOINT_NAMES", "POSE_DOF",
    "NUM_KEYPOINTS", "__version__",
]
