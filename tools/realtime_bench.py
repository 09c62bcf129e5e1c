#!/usr/bin/env python3
"""Issue 15's figures: what an evaluation costs by renderer and batch size,
and tracking time against a baseline build, in one run.

usage: realtime_bench.py BASELINE_HTTRACK [--httrack PATH] [--seq DIR]
                         [--frames F] [--rounds R] [--batches 1,6,20,60]
                         [--runs N] [--doc FILE]

1. scoring-table: `httrack bench cost --json --batch B`, with random
   candidates and with a finger step's (--finger-step), for each batch size
   B, N runs each (the median and range over the runs of each run's median
   of 15 repetitions): per evaluation, FD scored in the ray caster's kernel
   (no depth tiles), the ray caster's depth tiles then FD's kernel, and the
   GL renderer's (OSMesa's) tiles then FD's kernel; the ratios.
2. track-ab-table: `httrack track -q SEQ --frames F` with this build's
   httrack and with BASELINE_HTTRACK, R rounds, alternating (the order
   flips every round, so neither always runs first), on SEQ and (unless
   --no-vga) on the same sequence at 640x480 that this build's `httrack
   synth --camera kinect1` makes; the median and range of the s/frame
   summary line, frames a second, the evaluations a frame, and whether the
   poses written are byte for byte the baseline's (else the keypoint error
   of both against the sequence's poses.csv, by `httrack eval --partial`).

A 2-core virtual machine runs the same code 1.3-2x slower from one minute
to the next; only the alternating runs of one invocation compare. Needs
only the Python standard library.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile

from tool_common import add_doc_option, default_httrack, run_checked, write_between

SUMMARY = re.compile(r"([0-9.]+) s/frame.*?([0-9]+) evaluations/frame")


def med_range(v, scale=1.0, fmt="%.1f"):
    return (fmt + " (" + fmt + "-" + fmt + ")") % (scale * statistics.median(v),
                                                   scale * min(v), scale * max(v))


CANDIDATES = [("random", []), ("finger step", ["--finger-step"])]


def scoring_table(httrack, seq, batches, runs):
    rows = []
    gl_name = "osmesa"
    for kind, flags in CANDIDATES:
        for b in batches:
            score, cl, gl, diff, delta = [], [], [], 0.0, False
            for _ in range(runs):
                cmd = [httrack, "bench", "cost", "--json", "--batch", str(b), "--reps",
                       "15"] + flags
                if seq:
                    cmd += ["--seq", seq]
                j = json.loads(run_checked(cmd))
                sc = j["scoring_in_ray_caster_per_eval_median_s"]
                rb = j["renderer_backends_per_eval_median_s"]
                if sc["fd"] is None:
                    sys.exit("realtime_bench.py: %s has no scoring ray caster (no OpenCL?)"
                             % httrack)
                score.append(sc["fd"])
                cl.append(rb["opencl_render_fd"])
                gl.append(rb["osmesa_render_fd"])
                gl_name = rb["gl_renderer"]
                diff = max(diff, sc["max_relative_cost_difference"])
                delta = delta or bool(sc.get("as_differences"))
            rows.append("| %s | %d | %s | %s | %s | %s | %.2f | %.2f | %.1g |" % (
                kind, b, "as differences" if delta else "whole", med_range(score, 1e6),
                med_range(cl, 1e6), med_range(gl, 1e6),
                statistics.median(cl) / statistics.median(score),
                statistics.median(gl) / statistics.median(score), diff))
    head = ("| candidates | poses a batch | scored | scored in the ray caster: render + FD "
            "(us) | ray caster's tiles, then FD's kernel (us) | %s's tiles, then FD's kernel "
            "(us) | tiles / scored | %s / scored | largest cost difference (relative) |\n"
            "|---|---|---|---|---|---|---|---|---|" % (gl_name, gl_name))
    return (head + "\n" + "\n".join(rows) + "\n\nPer evaluation, median (range) of %d runs "
            "of `httrack bench cost --json --batch B` (random candidates) and `httrack bench "
            "cost --json --batch B --finger-step` (pose k moves finger parameter k mod 20 "
            "alone, as Torczon's finger step does), each the median of 15 repetitions in "
            "turn; frame %s." % (runs, seq + " 50" if seq else "rendered (the paper pose)"))


def track_once(httrack, seq, frames, out):
    r = subprocess.run([httrack, "track", "-q", "--force", seq, "-o", out, "--frames",
                        str(frames)], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("realtime_bench.py: %s track failed (%d): %s"
                 % (httrack, r.returncode, r.stderr.strip()))
    m = SUMMARY.search(r.stdout + r.stderr)
    if not m:
        sys.exit("realtime_bench.py: no summary line from %s track" % httrack)
    return float(m.group(1)), int(m.group(2))


def keypoint_mean(httrack, out, seq):
    text = run_checked([httrack, "eval", "--partial", out, seq])
    m = re.search(r"keypoints ([0-9.]+) mm mean", text)
    return m.group(1) if m else "?"


def track_rows(httrack, baseline, label, seq, frames, rounds, tmp):
    """Alternating runs of both builds on one sequence: its table rows and
    how the poses compare."""
    bins = [("baseline", baseline), ("now", httrack)]
    times = {k: [] for k, _ in bins}
    evals = {}
    out = os.path.join(tmp, label.replace(" ", "-"))
    for r in range(rounds):
        for name, exe in (bins if r % 2 == 0 else bins[::-1]):
            spf, epf = track_once(exe, seq, frames, os.path.join(out, name))
            times[name].append(spf)
            evals[name] = epf
    same = (open(os.path.join(out, "baseline", "poses.csv"), "rb").read() ==
            open(os.path.join(out, "now", "poses.csv"), "rb").read())
    if same:
        poses = "byte for byte the baseline's"
    else:
        poses = "differ: keypoints %s mm mean (baseline %s)" % (
            keypoint_mean(httrack, os.path.join(out, "now"), seq),
            keypoint_mean(httrack, os.path.join(out, "baseline"), seq))
    ratio = statistics.median(times["now"]) / statistics.median(times["baseline"])
    rows = []
    for name, _ in bins:
        rows.append("| %s | %s | %s | %.1f | %d |" % (
            label, name, med_range(times[name], fmt="%.3f"), 1.0 / statistics.median(times[name]),
            evals[name]))
    return rows, "%s: now / baseline %.2f (medians), poses %s" % (label, ratio, poses)


def track_table(httrack, baseline, seq, frames, rounds, vga):
    tmp = tempfile.mkdtemp(prefix="realtime-bench-")
    seqs = [("paper sequence", seq)]
    if vga:
        # the paper's sequence (100 frames) seen by a 640x480 camera
        # (Kinect v1's intrinsics), made by this build
        vseq = os.path.join(tmp, "vga-seq")
        run_checked([httrack, "synth", "-q", "-o", vseq, "--camera", "kinect1"])
        seqs.append(("640x480 (kinect1)", vseq))
    rows, notes = [], []
    for label, sq in seqs:
        r, note = track_rows(httrack, baseline, label, sq, frames, rounds, tmp)
        rows += r
        notes.append(note)
    return ("| sequence | build | s/frame, median (range) | frames/s (median) | "
            "evaluations/frame |\n|---|---|---|---|---|\n" + "\n".join(rows) + "\n\n" +
            "; ".join(notes) + ". %d alternating runs of each, `httrack track -q SEQ --frames "
            "%d`: the paper sequence %s%s; baseline %s." % (
                rounds, frames, os.path.relpath(seq),
                " and `httrack synth -o SEQ --camera kinect1` (the same hand and motion "
                "at 640x480, fx 588)" if vga else "",
                os.path.relpath(baseline)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("baseline", help="the baseline build's httrack")
    ap.add_argument("--httrack", default=default_httrack(), help="this build's httrack")
    ap.add_argument("--seq", default=os.path.join("build", "paper", "seq-paper"),
                    help="the sequence tracked (and bench cost's frame 50)")
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--rounds", type=int, default=10)
    ap.add_argument("--batches", default="1,6,20,60")
    ap.add_argument("--runs", type=int, default=3, help="bench cost runs a batch size")
    ap.add_argument("--no-vga", action="store_true",
                    help="leave out the 640x480 sequence (httrack synth --camera kinect1)")
    add_doc_option(ap)
    a = ap.parse_args()
    for p in (a.baseline, a.httrack):
        if not os.access(p, os.X_OK):
            ap.error("%s is not an executable" % p)
    if not os.path.exists(os.path.join(a.seq, "camera.json")):
        ap.error("%s is not a sequence folder (httrack synth -o %s)" % (a.seq, a.seq))
    if a.frames < 1 or a.rounds < 1 or a.runs < 1:
        ap.error("--frames, --rounds and --runs want at least 1")
    try:
        batches = [int(b) for b in a.batches.split(",")]
    except ValueError:
        ap.error("--batches wants numbers separated by commas, not %r" % a.batches)
    scoring = scoring_table(a.httrack, a.seq, batches, a.runs)
    track = track_table(a.httrack, a.baseline, a.seq, a.frames, a.rounds, not a.no_vga)
    print(scoring + "\n\n" + track)
    if a.doc:
        write_between(a.doc, "scoring-table", scoring)
        write_between(a.doc, "track-ab-table", track)


if __name__ == "__main__":
    main()
