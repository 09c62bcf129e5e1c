#!/usr/bin/env python3
"""Median and range of the `httrack bench cost` figures over several runs.

Runs `httrack bench cost --json` N times and reports, per figure, the
median and the range over the runs, with the issue's targets.

usage: bench_cost.py [--httrack PATH] [--seq DIR] [--runs N] [--reps R] [--json]

One run of `httrack bench cost` already takes the fastest of R repetitions
of each timing; on a shared 2-core machine the runs themselves still differ
by 20-40% (scheduling, the host's load), so one run's figures are not worth
quoting. This script runs it N times (default 7) and prints each figure's
median and min..max, so docs/benchmarks.md can quote medians with their spread:

  per evaluation: F nearest and trilinear (OpenCL, batched), the
  two-sided FD (OpenCL, batched, timed in turn with F), d2 with the early
  break and d2 by brute force, their ratios to F trilinear; FD / F on the
  same batch, with tiles in cache and fresh from the renderer;
  the reduction's share of the render time of the same batch, with tiles
  in cache (the same tiles again and again) and fresh from the renderer
  (render then F in turn, as in tracking).

Needs only the Python standard library.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

from tool_common import default_httrack


FIGURES = [
    # key, label, unit
    ("f_nearest_us", "F nearest, OpenCL, per evaluation", "us"),
    ("f_trilinear_us", "F trilinear, OpenCL, per evaluation", "us"),
    ("fd_us", "FD (two-sided), OpenCL, per evaluation", "us"),
    ("fd_over_f", "FD / F trilinear, tiles in cache", "x"),
    ("fd_over_f_fresh", "FD / F trilinear, fresh tiles", "x"),
    ("d2_us", "d2 early break, per evaluation", "us"),
    ("d2_brute_us", "d2 brute force, per evaluation", "us"),
    ("render_us", "render, per pose", "us"),
    ("d2_over_f", "d2 early break / F trilinear", "x"),
    ("d2_brute_over_f", "d2 brute force / F trilinear", "x"),
    ("d2_brute_over_f_nearest", "d2 brute force / F nearest", "x"),
    ("share_cached", "reduction / render, tiles in cache", "%"),
    ("share_fresh", "reduction / render, fresh tiles", "%"),
]


def one_run(httrack, seq, reps):
    cmd = [httrack, "bench", "cost", "--json", "--reps", str(reps)]
    if seq:
        cmd += ["--seq", seq]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    j = json.loads(out)
    pe = j["per_eval_s"]
    return {
        "f_nearest_us": 1e6 * pe["f_nearest_cl"],
        "f_trilinear_us": 1e6 * pe["f_trilinear_cl"],
        "fd_us": 1e6 * pe["fd_cl"],
        "fd_over_f": j["ratio_to_f_trilinear"]["fd"],
        "fd_over_f_fresh": j["ratio_to_f_trilinear"]["fd_fresh"],
        "d2_us": 1e6 * pe["d2"],
        "d2_brute_us": 1e6 * pe["d1_d2_bruteforce"],
        "render_us": 1e6 * pe["render"],
        "d2_over_f": pe["d2"] / pe["f_trilinear_cl"],
        "d2_brute_over_f": pe["d1_d2_bruteforce"] / pe["f_trilinear_cl"],
        "d2_brute_over_f_nearest": pe["d1_d2_bruteforce"] / pe["f_nearest_cl"],
        "share_cached": 100 * j["batch_s"]["reduce_share_of_render"],
        "share_fresh": 100 * j["fresh_batch_median_s"]["reduce_share_of_render"],
    }, j


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--httrack", default=os.environ.get("HTTRACK", default_httrack()),
                    help="the httrack binary (default: $HTTRACK, then build/tools/httrack)")
    ap.add_argument("--seq", help="sequence folder (httrack synth -o DIR); default: "
                    "httrack's own rendered frame")
    ap.add_argument("--runs", type=int, default=7,
                    help="runs of httrack bench cost (default 7)")
    ap.add_argument("--reps", type=int, default=30,
                    help="repetitions of each timing inside a run (default 30)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args()
    if a.runs < 1 or a.reps < 1:
        ap.error("--runs and --reps must be positive")
    runs, first = [], None
    for i in range(a.runs):
        try:
            r, j = one_run(a.httrack, a.seq, a.reps)
        except (OSError, subprocess.CalledProcessError, ValueError, KeyError) as e:
            msg = getattr(e, "stderr", "") or str(e)
            sys.exit(f"bench_cost.py: run {i + 1}: {a.httrack} bench cost failed: {msg}")
        runs.append(r)
        first = first or j
    stats = {k: {"median": statistics.median(r[k] for r in runs),
                 "min": min(r[k] for r in runs), "max": max(r[k] for r in runs)}
             for k, _, _ in FIGURES}
    if a.json:
        print(json.dumps({"runs": a.runs, "reps": a.reps, "device": first["device"],
                          "roi": first["roi"], "batch": first["batch"],
                          "model_points_per_pose": first["model_points_per_pose"],
                          "figures": stats}, indent=1))
        return
    print(f"httrack bench cost, {a.runs} runs of {a.reps} repetitions; batch of "
          f"{first['batch']} poses, {first['model_points_per_pose']:.0f} model points a "
          f"pose, ROI {first['roi'][2]}x{first['roi'][3]}; {first['device']}")
    print()
    print("| figure | median | range over the runs |")
    print("|---|---|---|")
    for k, label, unit in FIGURES:
        s = stats[k]
        fmt = ("{:.1f}" if unit in ("us", "%") else "{:.2f}" if k.startswith("fd_over")
               else "{:.0f}")
        print(f"| {label} | {fmt.format(s['median'])} {unit} | "
              f"{fmt.format(s['min'])}..{fmt.format(s['max'])} |")
    print()
    print("targets: F at least 1000x faster than exact d2 (rendering excluded); the "
          "reduction under 10% of the render time of the same batch; FD at most 1.25x F")


if __name__ == "__main__":
    main()
