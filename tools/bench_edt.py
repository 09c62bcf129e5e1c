#!/usr/bin/env python3
"""Time the handtrack EDT against SciPy and the `edt` package (seung-lab) on
the same occupancy grids, in the same run, and check that all agree.

usage: bench_edt.py [--httrack PATH] [--repeat N] [--json]

Runs `httrack bench edt --json --dump DIR` (a synthetic hand frame at 2 mm
and at 1 mm), loads DIR/occ_*.npy (1 = feature voxel) and DIR/vol_*.npy (the
C reference volume, mm), then times on each grid:
  scipy.ndimage.distance_transform_edt(~occ)        single-threaded
  edt.edt(~occ, parallel=1) and edt.edt(..., parallel=0 = all cores)
and prints their medians beside httrack's (which include the voxelization),
with the ratios. Every result must match the C reference to 1e-4 mm.

Needs numpy, scipy and edt: python3 -m venv VENV && VENV/bin/pip install
numpy scipy edt.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.ndimage

try:
    import edt as edt_mod
except ImportError:  # pragma: no cover - told to the user below
    edt_mod = None


def default_httrack():
    here = os.path.dirname(os.path.abspath(__file__))
    for build in ("build", "build-edt"):
        cand = os.path.join(here, "..", build, "tools", "httrack")
        if os.path.exists(cand):
            return os.path.normpath(cand)
    return "httrack"


def median_ms(fn, repeat):
    fn()  # warm-up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--httrack", default=os.environ.get("HTTRACK", default_httrack()))
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    if edt_mod is None:
        sys.exit("bench_edt.py: the `edt` package is missing: pip install edt")

    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run(
            [args.httrack, "bench", "edt", "--json", "--repeat", str(args.repeat),
             "--dump", tmp],
            check=True, capture_output=True, text=True).stdout
        bench = json.loads(out)
        rows = []
        for r in bench["results"]:
            vx = r["voxel_mm"]
            occ = np.load(os.path.join(tmp, f"occ_{vx:g}mm.npy")) > 0.5
            ref = np.load(os.path.join(tmp, f"vol_{vx:g}mm.npy")).astype(np.float64)
            assert list(occ.shape) == r["shape"], (occ.shape, r["shape"])
            background = ~occ  # both libraries measure distance to the nearest 0
            labels = background.astype(np.uint8)

            d_scipy = scipy.ndimage.distance_transform_edt(background) * vx
            d_edt1 = edt_mod.edt(labels, black_border=False, parallel=1) * vx
            d_edt0 = edt_mod.edt(labels, black_border=False, parallel=0) * vx
            for name, d in (("scipy", d_scipy), ("edt", d_edt1), ("edt parallel", d_edt0)):
                err = float(np.max(np.abs(d - ref)))
                if err > 1e-4 * max(1.0, float(ref.max())):
                    sys.exit(f"bench_edt.py: {name} differs from httrack by {err} mm "
                             f"at {vx} mm voxels")

            t_scipy = median_ms(lambda: scipy.ndimage.distance_transform_edt(background),
                                args.repeat)
            t_edt1 = median_ms(lambda: edt_mod.edt(labels, black_border=False, parallel=1),
                               args.repeat)
            t_edt0 = median_ms(lambda: edt_mod.edt(labels, black_border=False, parallel=0),
                               args.repeat)
            rows.append({
                "voxel_mm": vx, "shape": r["shape"], "voxels": r["voxels"],
                "httrack_opencl_ms": r["opencl_ms"], "httrack_c_ms": r["c_ms"],
                "scipy_ms": t_scipy, "edt_ms": t_edt1, "edt_parallel_ms": t_edt0,
                "edt_over_opencl": t_edt1 / r["opencl_ms"],
                "scipy_over_opencl": t_scipy / r["opencl_ms"],
                "edt_parallel_over_opencl": t_edt0 / r["opencl_ms"],
                "agree": True,
            })

    if args.json:
        print(json.dumps({"device": bench["device"], "points": bench["points"],
                          "repeat": args.repeat, "numpy": np.__version__,
                          "scipy": scipy.__version__, "results": rows}, indent=1))
        return
    print(f"synthetic hand frame: {bench['points']} points, margin 30 mm; "
          f"median of {args.repeat}; OpenCL device: {bench['device']}")
    print("httrack times include the voxelization; scipy and edt get the grid ready-made.")
    print("All results agree with the C reference to 1e-4 mm.\n")
    hdr = (f"{'voxel':>5} {'shape z,y,x':>14} {'OpenCL':>8} {'C ref':>8} {'scipy':>8} "
           f"{'edt':>8} {'edt -j0':>8} {'edt/CL':>7} {'scipy/CL':>8} {'edt-j0/CL':>9}")
    print(hdr)
    for r in rows:
        shape = "x".join(str(s) for s in r["shape"])
        print(f"{r['voxel_mm']:>5g} {shape:>14} {r['httrack_opencl_ms']:>8.2f} "
              f"{r['httrack_c_ms']:>8.2f} {r['scipy_ms']:>8.2f} {r['edt_ms']:>8.2f} "
              f"{r['edt_parallel_ms']:>8.2f} {r['edt_over_opencl']:>7.1f} "
              f"{r['scipy_over_opencl']:>8.1f} {r['edt_parallel_over_opencl']:>9.1f}")
    print("\n(ms; edt -j0 = edt with parallel=0, all cores)")


if __name__ == "__main__":
    main()
