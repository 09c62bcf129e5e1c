#!/usr/bin/env python3
"""Initialisation alone on synthetic frames: how often ht_initialize() finds the pose.

Each of N frames (default 50) is one random pose of the default hand rendered
by the library (320x240, the paper's camera) and handed to ht_initialize()
with no prior pose; the result is scored by its mean keypoint error (mm, the
21 keypoints) against the pose that made the frame.

The random poses (seeded, --seed):
  - global orientation: the default pose (palm facing the camera, fingers up
    the image) turned about a uniformly random axis by an angle drawn
    uniformly in [0, --max-deg] (default 60 degrees);
  - palm centre: 400..600 mm from the camera, within +-40 mm of the optical
    axis sideways;
  - fingers: each flexion uniform in [0, 0.6 x its upper limit], each
    abduction uniform in 0.6 x its limits (the model's ht_pose_limits()).

--forearm adds a forearm to every frame: a capsule of radius 24 mm from the
wrist keypoint to the elbow, 300 mm, ray-cast exactly here (numpy) and
merged with the hand's depth (the nearer surface wins), so that the initialisation cuts
it off at the wrist and takes the fingers' end from it, as on a real
camera's frames. It runs along the hand's axis (middle finger's MCP to
wrist) where that leads away from the camera or parallel to the image; an
axis that leads towards the camera is bent at the wrist into the plane
parallel to the image (the elbow of a user facing the camera is not nearer
than the wrist; the bend is the axis's tilt, at most --max-deg).
--forearm-any-way keeps the forearm on the hand's axis whichever way it
leads. Their tables go between the "<!-- init-synth-forearm-table -->" and
"<!-- init-synth-forearm-any-table -->" markers.

--seed takes a comma-separated list: each seed draws its own N frames, and
the table has rows for each (docs/benchmarks.md's: 13, on which the
initialisation's constants were chosen, and 7, held out).

Prints one line per frame and a summary: the share of frames within 10 mm
(--within), the median and the time a frame; --doc FILE writes the summary
table into FILE (docs/benchmarks.md) between its "<!-- init-synth-table -->"
markers (--readme FILE: the old name);
--csv keeps the per-frame rows.

usage: init_experiment.py [--frames N] [--seed S[,S...]] [--max-deg D]
                          [--forearm | --forearm-any-way] [--doc docs/benchmarks.md]
Needs numpy and scipy (build/venv has them).
"""
import argparse
import os
import sys
import time

import numpy as np

from tool_common import ROOT, add_doc_option, write_between

sys.path.insert(0, os.path.join(ROOT, "bindings", "python"))
import handtrack as ht  # noqa: E402


def random_pose(rng, max_deg):
    from scipy.spatial.transform import Rotation

    lo, hi = ht.Pose.limits()
    p = ht.Pose().as_array()
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = np.radians(rng.uniform(0, max_deg))
    p[3:6] = Rotation.from_rotvec(axis * angle).as_rotvec()
    p[0:2] = rng.uniform(-40, 40, size=2)
    p[2] = rng.uniform(400, 600)
    for i in range(6, 26):
        name = ht.PARAM_NAMES[i]
        if name.endswith("_abd"):
            p[i] = rng.uniform(0.6 * lo[i], 0.6 * hi[i])
        else:
            p[i] = rng.uniform(0, 0.6 * hi[i])
    return p


FOREARM_RADIUS_MM, FOREARM_LENGTH_MM = 24.0, 300.0


def capsule_depth(cam, a, b, r):
    """Depth (mm, 0 = missed) of the capsule a-b of radius r, ray-cast through
    every pixel centre of cam: the nearest of the cylinder between the end
    planes and the two end spheres."""
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64),
                       np.arange(cam.height, dtype=np.float64))
    d = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    e = b - a
    length = np.linalg.norm(e)
    e /= length
    t_best = np.full(u.shape, np.inf)
    # cylinder: |(p - a) - ((p - a).e) e| = r, p = t d, 0 <= (p - a).e <= length
    de = d @ e
    dp = d - de[..., None] * e
    ap = -a - (-a @ e) * e
    qa, qb, qc = (dp * dp).sum(-1), (dp * ap).sum(-1), ap @ ap - r * r
    disc = qb * qb - qa * qc
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (-qb - np.sqrt(disc)) / qa
        s = t * de - a @ e
        hit = (disc >= 0) & (t > 0) & (s >= 0) & (s <= length)
    t_best = np.where(hit, t, t_best)
    for c in (a, b):  # the end spheres: |t d - c| = r
        bc = d @ c
        disc = bc * bc - (c @ c - r * r)
        with np.errstate(invalid="ignore"):
            t = bc - np.sqrt(disc)
        hit = (disc >= 0) & (t > 0) & (t < t_best)
        t_best = np.where(hit, t, t_best)
    return np.where(np.isfinite(t_best), t_best * d[..., 2], 0.0)


def with_forearm(cam, depth, pose, any_way=False):
    """depth with the forearm of --forearm (any_way: --forearm-any-way)
    merged in (uint16 mm)."""
    k = ht.keypoints(pose)
    wrist, mcp = k[ht.KEYPOINT_NAMES.index("wrist")], k[ht.KEYPOINT_NAMES.index("middle_mcp")]
    axis = wrist - mcp
    if not any_way:
        axis[2] = max(axis[2], 0.0)
    axis /= np.linalg.norm(axis)
    arm = capsule_depth(cam, wrist, wrist + FOREARM_LENGTH_MM * axis, FOREARM_RADIUS_MM)
    arm = np.rint(arm).astype(np.uint16)
    out = depth.copy()
    both = (arm > 0) & ((out == 0) | (arm < out))
    out[both] = arm[both]
    return out


def run_seed(t, seed, a):
    """The frames of one seed: rows of (seed, frame, degrees, error, time, hand pixels)."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(a.frames):
        truth = random_pose(rng, a.max_deg)
        depth = t.render_depth([ht.Pose(truth)])[0]
        if a.forearm or a.forearm_any_way:
            depth = with_forearm(t.camera, depth, ht.Pose(truth), a.forearm_any_way)
        t0 = time.perf_counter()
        try:
            pose, st = t.initialize(depth)
            err = float(np.linalg.norm(ht.keypoints(pose) - ht.keypoints(ht.Pose(truth)),
                                       axis=1).mean())
        except ht.HandtrackError as e:
            err, st = float("inf"), {"hand_pixels": 0}
            print("seed %d frame %d: %s" % (seed, k, e), file=sys.stderr)
        dt = time.perf_counter() - t0
        deg = np.degrees(np.linalg.norm(truth[3:6]))
        rows.append((seed, k, deg, err, dt, int(st.get("hand_pixels", 0))))
        print("seed %d frame %2d: turned %4.1f deg, %5d hand pixels, mean keypoint error "
              "%6.1f mm, %.1f s" % (seed, k, deg, rows[-1][5], err, dt), flush=True)
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=50)
    ap.add_argument("--seed", default="13", help="comma-separated seeds (default 13)")
    ap.add_argument("--max-deg", type=float, default=60.0)
    ap.add_argument("--within", type=float, default=10.0, help="mm (default 10)")
    ap.add_argument("--forearm", action="store_true",
                    help="add a forearm to every frame: a 300 mm capsule from the wrist, bent "
                         "into the image's plane where the hand's axis leads towards the camera")
    ap.add_argument("--forearm-any-way", action="store_true",
                    help="the same, kept on the hand's axis whichever way it leads")
    ap.add_argument("--renderer", default="auto", help="auto (default), opencl, osmesa or egl")
    ap.add_argument("--csv", help="per-frame rows to this CSV")
    add_doc_option(ap)
    a = ap.parse_args()
    seeds = [int(x) for x in a.seed.split(",")]
    cam = ht.Camera.default()
    rows = []
    with ht.Tracker(cam, renderer=a.renderer) as t:
        renderer, device = t.renderer, t.device
        for seed in seeds:
            rows += run_seed(t, seed, a)
    if a.csv:
        with open(a.csv, "w") as f:
            f.write("seed,frame,turned_deg,mean_keypoint_error_mm,time_s,hand_pixels\n")
            for r in rows:
                f.write("%d,%d,%.2f,%.3f,%.3f,%d\n" % r)
    lines = ["| seed | frames turned by | frames | within %g mm | median error (mm) | "
             "mean time (s) |" % a.within, "|---|---|---|---|---|---|"]
    for seed in seeds:
        mine = [r for r in rows if r[0] == seed]
        errs = np.array([r[3] for r in mine])
        degs = np.array([r[2] for r in mine])
        times = np.array([r[4] for r in mine])
        for lo_deg, hi_deg in ((0, 30), (30, a.max_deg), (0, a.max_deg)):
            sel = (degs >= lo_deg) & (degs <= hi_deg)
            if not sel.any():
                continue
            lines.append("| %d | %g..%g deg | %d | %.0f%% | %.1f | %.2f |" % (
                seed, lo_deg, hi_deg, sel.sum(), 100 * np.mean(errs[sel] <= a.within),
                np.median(errs[sel]), times[sel].mean()))
    lines += ["", "Renderer: %s; %s." % (renderer, device)]
    text = "\n".join(lines)
    print(text)
    if a.doc:
        if a.forearm_any_way:
            write_between(a.doc, "init-synth-forearm-any-table", text)
        elif a.forearm:
            write_between(a.doc, "init-synth-forearm-table", text)
        else:
            write_between(a.doc, "init-synth-table", text)


if __name__ == "__main__":
    main()
