"""handtrack.h: "The library never prints or exits": errors come back as
status codes and texts, never on the process's stdout or stderr. A child
process drives the library through the binding on a fresh PoCL kernel
cache (so every kernel is compiled: PoCL's compiler printed "22 warnings
generated." for the ray caster until its build options said -w), on the
success paths and on failing ones, with and without an OpenCL platform;
its stdout and stderr must be empty."""

import os
import subprocess
import sys
import textwrap

CHILD = textwrap.dedent("""
    import numpy as np
    import handtrack as ht
    cam = ht.Camera.default()
    for backend in ("auto", "c"):
        with ht.Tracker(cam, backend=backend) as t:
            depth = t.render_depth(ht.Pose())[0]
            t.track(depth, ht.Pose())
            t.costs(depth, [ht.Pose()])
            t.distance_volume(cam.depth_to_points(depth))
            for bad in (lambda: t.track(np.zeros_like(depth), ht.Pose()),
                        lambda: t.render_depth([]),
                        lambda: t.initialize(np.zeros_like(depth))):
                try:
                    bad()
                except (ht.HandtrackError, ValueError):
                    pass
    for bad in (lambda: ht.Camera.read_json("/nonexistent/camera.json"),
                lambda: ht.HandShape.read_json("/nonexistent/shape.json")):
        try:
            bad()
        except (ht.HandtrackError, OSError):
            pass
""")


def run_child(env_extra, tmp_path):
    env = dict(os.environ)
    env.update(env_extra)
    env["POCL_CACHE_DIR"] = str(tmp_path / "pocl-cache")
    env["PYTHONWARNINGS"] = "error"  # a Python warning would also be output
    return subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                          env=env, timeout=600)


def test_the_library_prints_nothing(tmp_path):
    r = run_child({}, tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == "", (r.stdout, r.stderr)


def test_the_library_prints_nothing_without_an_opencl_platform(tmp_path):
    (tmp_path / "no-vendors").mkdir()
    r = run_child({"OCL_ICD_VENDORS": str(tmp_path / "no-vendors")}, tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == "", (r.stdout, r.stderr)
