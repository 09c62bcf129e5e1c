#!/usr/bin/env python3
"""A hand that is not the model's, tracked from perturbed starts.

The observation is made by a hand whose shape differs from the tracker's
model: fingers 15% thicker, palm 10% wider, the whole hand 7% larger
(`httrack synth --shape`, with 2 mm depth noise and 10% of the hand pixels
missing, as much again along the silhouette). It is tracked from 20
perturbed starts (fixed seeds 1..20: the first frame's true pose with the
palm moved 15 mm in a random direction, turned 10 degrees about a random
axis, and every finger angle moved by up to +-0.2 rad, within the joint
limits) with F and with the two-sided cost FD, each without and with
calibration (`httrack track --calibrate`). For each it reports the mean
keypoint error over the frames (`httrack eval`), its mean, median and worst
over the starts.

usage: shape_experiment.py [--httrack PATH] [--out DIR] [--starts N]
                           [--frames N] [--calibrate N] [--doc docs/benchmarks.md]

With --doc FILE (--readme FILE: the old name), the table replaces the one
between FILE's (docs/benchmarks.md's) "<!-- shape-table -->" markers. Needs numpy (build/venv has it).
"""
import argparse
import json
import os
import sys
import time

import numpy as np

from tool_common import ROOT, add_doc_option, default_httrack, run_checked, write_between

sys.path.insert(0, os.path.join(ROOT, "bindings", "python"))


def mismatched_shape(ht):
    """Fingers 15% thicker, palm 10% wider (the finger bases with it), the
    whole hand 7% larger than the default hand."""
    s = ht.HandShape()
    s.scale = 1.07
    s.finger_radius_mm = s.finger_radius_mm * 1.15
    s.palm_width_mm *= 1.10
    base = s.finger_base_mm.copy()
    base[:, 0] *= 1.10
    s.finger_base_mm = base
    return s


def perturbed(ht, pose, seed):
    """The pose with the palm moved 15 mm and turned 10 degrees in random
    directions and every finger angle moved by up to +-0.2 rad."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    p = pose.as_array().copy()
    d = rng.normal(size=3)
    p[0:3] += 15.0 * d / np.linalg.norm(d)
    axis = rng.normal(size=3)
    turn = Rotation.from_rotvec(np.radians(10.0) * axis / np.linalg.norm(axis))
    p[3:6] = (turn * Rotation.from_rotvec(p[3:6])).as_rotvec()
    lo, hi = ht.Pose.limits()
    p[6:] = np.clip(p[6:] + rng.uniform(-0.2, 0.2, size=20), lo[6:], hi[6:])
    return ht.Pose(p)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--httrack", default=os.environ.get("HTTRACK", default_httrack()))
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "shape-experiment"))
    ap.add_argument("--starts", type=int, default=20)
    ap.add_argument("--frames", type=int, default=12, help="frames tracked (default 12)")
    ap.add_argument("--calibrate", type=int, default=6,
                    help="frames the calibration fits (default 6)")
    add_doc_option(ap)
    a = ap.parse_args()
    import handtrack as ht

    os.makedirs(a.out, exist_ok=True)
    shape_path = os.path.join(a.out, "shape_mismatched.json")
    mismatched_shape(ht).write_json(shape_path)
    seq = os.path.join(a.out, "seq")
    run_checked([a.httrack, "synth", "-q", "--force", "-o", seq, "-n", str(a.frames), "--shape", shape_path,
                 "--noise", "2", "--missing", "0.1"])
    truth0 = ht.Pose(ht.read_poses_csv(os.path.join(seq, "poses.csv"))[0])
    configs = [("F", ["--cost", "f"]), ("FD", ["--cost", "fd"]),
               ("F + calibration", ["--cost", "f", "--calibrate", str(a.calibrate)]),
               ("FD + calibration", ["--cost", "fd", "--calibrate", str(a.calibrate)])]
    errors = {name: [] for name, _ in configs}
    t0 = time.time()
    for seed in range(1, a.starts + 1):
        init = os.path.join(a.out, "start-%02d.csv" % seed)
        ht.write_poses_csv(init, [perturbed(ht, truth0, seed)])
        for name, flags in configs:
            res = os.path.join(a.out, "run-%02d-%s" % (seed, name.replace(" + ", "-").lower()))
            run_checked([a.httrack, "track", "-q", "--force", seq, "-o", res, "--init", init] + flags)
            ev = json.loads(run_checked([a.httrack, "eval", res, seq, "--json"]))
            errors[name].append(ev["summary"]["keypoint_error_mean_mm"])
        print("start %2d: %s  (%.0f s)" % (seed, "  ".join(
            "%s %.2f" % (n, errors[n][-1]) for n, _ in configs), time.time() - t0), flush=True)
    lines = ["| cost | mean keypoint error over the %d starts (mm) | median | worst start |"
             " starts under 5 mm |" % a.starts, "|---|---|---|---|---|"]
    for name, _ in configs:
        e = np.array(errors[name])
        lines.append("| %s | %.2f | %.2f | %.2f | %d of %d |" % (
            name, e.mean(), np.median(e), e.max(), np.count_nonzero(e < 5.0), len(e)))
    lines.append("")
    lines.append("%d frames of `httrack synth --noise 2 --missing 0.1 --shape` (fingers 15%% "
                 "thicker, palm 10%% wider, hand 7%% larger); calibration on the first %d "
                 "frames; %.0f s in all." % (a.frames, a.calibrate, time.time() - t0))
    table = "\n".join(lines)
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write(table + "\n")
    with open(os.path.join(a.out, "errors.json"), "w") as f:
        json.dump(errors, f, indent=1)
    print(table)
    if a.doc:
        write_between(a.doc, "shape-table", table)
        print("%s: table updated" % a.doc)


if __name__ == "__main__":
    main()
