"""Finding libhandtrack.

Order (LightGBM's ``libpath.py``):

1. ``HANDTRACK_LIBRARY``: the full path of the shared library. When the
   variable is set it is the only candidate: an override that silently fell
   back to some other copy would hide which library is being tested.
2. A copy inside the package folder (``handtrack/libhandtrack.so``), as a
   wheel that bundles the library would ship it.
3. The system loader: ``ctypes.util.find_library("handtrack")``, then the
   soname ``libhandtrack.so.0`` (``LD_LIBRARY_PATH``, ``ld.so.cache``,
   ``/usr/lib``...), which finds a ``meson install``-ed library.

If nothing loads, :class:`LibraryNotFoundError` lists every place tried and
why each failed.
"""

import ctypes
import ctypes.util
import os
import sys

ENV_VAR = "HANDTRACK_LIBRARY"
SONAME_MAJOR = 0

if sys.platform == "darwin":
    _PACKAGE_NAMES = ("libhandtrack.dylib", "libhandtrack.%d.dylib" % SONAME_MAJOR)
    _SONAME = "libhandtrack.%d.dylib" % SONAME_MAJOR
elif sys.platform == "win32":
    _PACKAGE_NAMES = ("handtrack.dll", "libhandtrack.dll")
    _SONAME = "handtrack.dll"
else:
    _PACKAGE_NAMES = ("libhandtrack.so", "libhandtrack.so.%d" % SONAME_MAJOR)
    _SONAME = "libhandtrack.so.%d" % SONAME_MAJOR


class LibraryNotFoundError(OSError):
    """libhandtrack could not be loaded; ``tried`` lists (place, reason)."""

    def __init__(self, tried):
        self.tried = list(tried)
        lines = ["cannot load libhandtrack; tried, in order:"]
        for place, why in self.tried:
            lines.append("  %s: %s" % (place, why))
        lines.append(
            "Set %s to the full path of libhandtrack.so (e.g. build/src/libhandtrack.so), "
            "copy the library into the package folder, or `meson install` it." % ENV_VAR
        )
        super().__init__("\n".join(lines))


def candidates(environ=None, package_dir=None):
    """The places to try, in order: a list of (description, path-or-name)."""
    environ = os.environ if environ is None else environ
    if package_dir is None:
        package_dir = os.path.dirname(os.path.abspath(__file__))
    override = environ.get(ENV_VAR)
    if override:
        return [("%s=%s" % (ENV_VAR, override), override)]
    out = [("package folder", os.path.join(package_dir, n)) for n in _PACKAGE_NAMES]
    found = ctypes.util.find_library("handtrack")
    if found:
        out.append(("system loader (find_library)", found))
    else:
        out.append(("system loader (find_library)", None))
    out.append(("system loader (soname)", _SONAME))
    return out


def load(environ=None, package_dir=None):
    """Loads the first candidate that works; returns (CDLL, path)."""
    tried = []
    for place, path in candidates(environ, package_dir):
        if path is None:
            tried.append((place, "ctypes.util.find_library('handtrack') found nothing"))
            continue
        if os.sep in path and not os.path.exists(path):
            tried.append((place if path in place else "%s %s" % (place, path), "no such file"))
            continue
        try:
            return ctypes.CDLL(path), path
        except OSError as e:
            tried.append((place if path in place else "%s %s" % (place, path), str(e)))
    raise LibraryNotFoundError(tried)
