"""Loading, version, declarations and layout against include/handtrack.h."""

import ctypes
import os
import pathlib
import re
import shutil
import subprocess
import sys

import pytest

import handtrack as ht
from handtrack import _ffi, _libpath

from conftest import BUILD, LIB, REPO

HEADER = REPO / "include" / "handtrack.h"


def test_package_version_is_the_library_version():
    assert ht.__version__ == ht.library_version()
    major, minor, patch = (int(x) for x in ht.__version__.split("."))
    assert _ffi.lib.ht_version_number() == major * 10000 + minor * 100 + patch


def test_status_names_come_from_the_library_table():
    assert ht.status_name(0) == "HT_OK"
    assert ht.status_name(-1) == "HT_ERR_INVALID_ARG"
    assert ht.status_name(-12) == "HT_ERR_CALLBACK"
    assert ht.status_string(-10) == "no hand pixels in the frame"
    for name in dir(_ffi):
        if name.startswith("HT_ERR_") or name == "HT_OK":
            assert ht.status_name(getattr(_ffi, name)) == name


@pytest.mark.skipif(not HEADER.exists(), reason="include/handtrack.h not in this tree")
def test_every_header_function_is_declared():
    text = HEADER.read_text()
    declared = set(re.findall(r"HT_API\s+[^;(]*?\b(ht_\w+)\s*\(", text))
    assert declared, "no HT_API function found in the header"
    assert declared == set(_ffi.signatures())


STRUCTS = {
    "ht_camera": _ffi.Camera_c, "ht_pose": _ffi.Pose_c, "ht_hand_shape": _ffi.HandShape_c,
    "ht_options": _ffi.Options_c, "ht_volume_info": _ffi.VolumeInfo_c,
    "ht_frame_stats": _ffi.FrameStats_c, "ht_mds_options": _ffi.MdsOptions_c,
    "ht_mds_problem": _ffi.MdsProblem_c, "ht_mds_result": _ffi.MdsResult_c,
}


def header_fields(text, name):
    """Field names of `typedef struct name {...} name;`, in order."""
    m = re.search(r"typedef struct %s \{(.*?)\} %s;" % (name, name), text, re.S)
    assert m, name
    body = re.sub(r"/\*.*?\*/", "", m.group(1), flags=re.S)
    names = []
    for decl in body.split(";"):
        decl = re.sub(r"\[[^]]*\]", "", decl).strip()
        if not decl:
            continue
        first, *rest = [d.strip() for d in decl.split(",")]
        names.append(re.findall(r"\w+", first)[-1])
        names += rest
    return names


@pytest.mark.skipif(not HEADER.exists(), reason="include/handtrack.h not in this tree")
def test_every_struct_field_is_mirrored():
    text = HEADER.read_text()
    for cname, py in STRUCTS.items():
        assert [f for f, _ in py._fields_] == header_fields(text, cname), cname


def _c_layout_program():
    """A C program printing sizeof and offsetof of every struct field the
    binding mirrors, in the order of the ctypes _fields_."""
    structs = STRUCTS
    lines = ["#include <stdio.h>", "#include <stddef.h>", '#include "handtrack.h"',
             "int main(void) {"]
    expect = []
    for cname, py in structs.items():
        lines.append('printf("%%zu\\n", sizeof(%s));' % cname)
        expect.append(ctypes.sizeof(py))
        for f, _ in py._fields_:
            lines.append('printf("%%zu\\n", offsetof(%s, %s));' % (cname, f))
            expect.append(getattr(py, f).offset)
    lines.append("return 0; }")
    return "\n".join(lines), expect


@pytest.mark.skipif(shutil.which("cc") is None or BUILD is None or not HEADER.exists(),
                    reason="needs a C compiler, the header and a build tree")
def test_struct_layout_matches_the_header(tmp_path):
    src, expect = _c_layout_program()
    (tmp_path / "layout.c").write_text(src)
    exe = tmp_path / "layout"
    subprocess.run(["cc", "-std=c11", "-I", str(REPO / "include"), "-I", str(BUILD / "include"),
                    str(tmp_path / "layout.c"), "-o", str(exe)], check=True)
    got = [int(x) for x in subprocess.run([str(exe)], check=True, capture_output=True,
                                          text=True).stdout.split()]
    assert got == expect


def _import_in_subprocess(env):
    code = "import handtrack"
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)


def test_missing_library_raises_with_every_place_tried():
    env = dict(os.environ, HANDTRACK_LIBRARY="/nonexistent/libhandtrack.so")
    r = _import_in_subprocess(env)
    assert r.returncode != 0
    assert "LibraryNotFoundError" in r.stderr
    assert "HANDTRACK_LIBRARY=/nonexistent/libhandtrack.so: no such file" in r.stderr


def test_a_library_of_another_major_version_is_refused_at_import(tmp_path):
    """bindings/python/README.md: the library's major version must be the
    package's. A copy of the package that says it is 1.x (the library is
    0.x) must not import; one that says 0.99.0 imports."""
    pkg = pathlib.Path(ht.__file__).parent
    major = int(ht.library_version().split(".")[0])
    for version, ok in (("%d.1.0" % (major + 1), False), ("%d.99.0" % major, True)):
        root = tmp_path / version
        shutil.copytree(pkg, root / "handtrack", ignore=shutil.ignore_patterns("*.so*"))
        (root / "handtrack" / "_version.py").write_text("__version__ = %r\n" % version)
        env = dict(os.environ, PYTHONPATH=str(root), HANDTRACK_LIBRARY=str(LIB))
        r = subprocess.run([sys.executable, "-c", "import handtrack; print(handtrack.__file__)"],
                           env=env, capture_output=True, text=True, cwd=tmp_path)
        if ok:
            assert r.returncode == 0 and str(root) in r.stdout, r.stderr
        else:
            assert r.returncode != 0
            assert "ImportError" in r.stderr and "needs major %d" % (major + 1) in r.stderr


def test_lookup_order_is_env_then_package_then_system(tmp_path):
    with_env = _libpath.candidates({"HANDTRACK_LIBRARY": "/x/lib.so"}, str(tmp_path))
    assert with_env == [("HANDTRACK_LIBRARY=/x/lib.so", "/x/lib.so")]
    places = [p for p, _ in _libpath.candidates({}, str(tmp_path))]
    assert places[0] == places[1] == "package folder"
    assert places[2:] == ["system loader (find_library)", "system loader (soname)"]


def test_without_any_library_the_error_lists_all_places(tmp_path, monkeypatch):
    monkeypatch.setattr(_libpath.ctypes.util, "find_library", lambda name: None)
    monkeypatch.setattr(_libpath, "_SONAME", "libhandtrack-absent-for-test.so.0")
    with pytest.raises(_libpath.LibraryNotFoundError) as ei:
        _libpath.load({}, str(tmp_path))
    places = [p for p, _ in ei.value.tried]
    assert len(places) == 4
    assert places[0].startswith("package folder " + str(tmp_path))
    assert "find_library('handtrack') found nothing" in str(ei.value)
    assert "libhandtrack-absent-for-test.so.0" in str(ei.value)


@pytest.mark.skipif(LIB is None, reason="library path unknown")
def test_a_copy_in_the_package_folder_is_found(tmp_path):
    shutil.copy(LIB, tmp_path / "libhandtrack.so")
    lib, path = _libpath.load({}, str(tmp_path))
    assert path == str(tmp_path / "libhandtrack.so")
    lib.ht_version_string.restype = ctypes.c_char_p
    assert lib.ht_version_string().decode() == ht.library_version()


def test_the_library_never_calls_osmesa_get_depth_buffer():
    """design.md: the GL renderers read depth with glReadPixels and never call
    OSMesaGetDepthBuffer (on Debian 12 it goes wrong once the context has
    grown): no call in src/, and the built library imports no such symbol
    (while it does import OSMesa's context calls where OSMesa is built, so
    that the symbol check can see an OSMesa import at all)."""
    calls = [str(p) for p in (REPO / "src").glob("*.[ch]")
             if re.search(r"OSMesaGetDepthBuffer\s*\(", p.read_text())]
    assert calls == [], calls
    if LIB is None or shutil.which("nm") is None:
        pytest.skip("no built library or no nm to list its imports")
    r = subprocess.run(["nm", "-D", "--undefined-only", str(LIB)], capture_output=True,
                       text=True, check=True)
    imports = set(re.findall(r"\bU (\S+)", r.stdout))
    assert "OSMesaGetDepthBuffer" not in imports
    if "osmesa" in ht.renderers_built():
        assert "OSMesaMakeCurrent" in imports, sorted(i for i in imports if "OSMesa" in i)
