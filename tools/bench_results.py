#!/usr/bin/env python3
"""What writing the results costs per frame as a sequence grows (httrack track).

A sequence of N frames whose first and last depth files are there and
whose N - 2 others are missing: `httrack track` tracks two frames and
writes a row for each of the N. The same two frames alone (N = 2) are
timed first; (time(N) - time(2)) / (N - 2) is then what a frame's results
cost to keep. For each N (default 1000 and 10000) it reports that, and
its ratio to the smallest N's, measured in the same run: about 1 when
writing costs the same at every frame, about N / N0 when every frame
rewrites all the rows before it.
--baseline HTTRACK runs a second binary (e.g. an older build) the same way.

usage: bench_results.py [--frames 1000,10000] [--httrack PATH] [--baseline PATH] [--json]
"""
import argparse
import json
import os
import shutil
import subprocess
import tempfile
import time

from tool_common import default_httrack, run_checked


def make_sequence(httrack, folder, n):
    run_checked([httrack, "synth", "-q", "-o", folder, "-n", "2"])
    os.rename(os.path.join(folder, "depth", "000001.png"),
              os.path.join(folder, "depth", "%06d.png" % (n - 1)))
    # the ground truth's first pose is the start; the rest of it is not needed
    with open(os.path.join(folder, "poses.csv")) as f:
        head = f.readline() + f.readline()
    with open(os.path.join(folder, "poses.csv"), "w") as f:
        f.write(head)
    os.remove(os.path.join(folder, "keypoints.csv"))


def time_run(httrack, seq, out):
    t0 = time.perf_counter()
    r = subprocess.run([httrack, "track", "-q", seq, "-o", out, "--backend", "c",
                        "--alternations", "1", "--max-evals-palm", "60",
                        "--max-evals-fingers", "120"], capture_output=True, text=True)
    dt = time.perf_counter() - t0
    if r.returncode not in (0, 1):  # 1: the missing frames are failed frames
        raise SystemExit("%s track failed (%d): %s" % (httrack, r.returncode, r.stderr))
    return dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", default="1000,10000")
    ap.add_argument("--httrack", default=default_httrack())
    ap.add_argument("--baseline", help="a second httrack to measure the same way")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    sizes = [int(x) for x in a.frames.split(",")]
    bins = [("httrack", a.httrack)] + ([("baseline", a.baseline)] if a.baseline else [])
    tmp = tempfile.mkdtemp(prefix="bench_results-")
    rows = []
    try:
        base = {}
        seq2 = os.path.join(tmp, "seq-2")
        make_sequence(a.httrack, seq2, 2)
        for label, exe in bins:
            base[label] = time_run(exe, seq2, os.path.join(tmp, "out-%s-2" % label))
        for n in sizes:
            seq = os.path.join(tmp, "seq-%d" % n)
            make_sequence(a.httrack, seq, n)
            for label, exe in bins:
                dt = time_run(exe, seq, os.path.join(tmp, "out-%s-%d" % (label, n)))
                rows.append({"binary": label, "frames": n, "seconds": dt,
                             "two_frames_seconds": base[label],
                             "us_per_frame": 1e6 * (dt - base[label]) / (n - 2)})
    finally:
        shutil.rmtree(tmp)
    for label, _ in bins:
        mine = [r for r in rows if r["binary"] == label]
        for r in mine:
            r["ratio_to_smallest"] = r["us_per_frame"] / mine[0]["us_per_frame"]
    if a.json:
        print(json.dumps(rows, indent=1))
        return
    print("| binary | frames | time (s) | the 2 tracked frames (s) | writing, per frame (us) | "
          "per frame, ratio to %d frames |" % sizes[0])
    print("|---|---|---|---|---|---|")
    for r in rows:
        print("| %s | %d | %.2f | %.2f | %.0f | %.2f |" % (
            r["binary"], r["frames"], r["seconds"], r["two_frames_seconds"], r["us_per_frame"],
            r["ratio_to_smallest"]))


if __name__ == "__main__":
    main()
