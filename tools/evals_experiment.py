#!/usr/bin/env python3
"""Evaluations a frame against accuracy: the search's levers, measured.

Synthesizes the paper's sequence and its "palm motion 10 mm + 5 deg /
frame" variant (as tools/paper_experiment.sh does), tracks both with FD
(the default cost) under each setting below, evaluates each run against
the ground truth, and prints one table: evaluations a frame, s a frame,
middle-PIP error, mean and worst keypoint error, per setting and sequence.
Issue 15's accuracy bar is the paper table's: middle PIP <= 0.03 rad,
keypoints <= 1 mm mean and no frame over 5 mm on the paper's sequence.

Settings (each an `httrack track` option; "default" is none):
  default                 6 alternations at most, both step orders first
  --palm-first            the first round in one order only
  --alternations 3 / 2    fewer palm + finger rounds
  --size-tol 0.03125      each step stops at a simplex twice as large
  --size-tol-max 0.0625   later rounds stop at the first round's final
                          simplex size (at most 1/16 of their own start)
  --max-evals-fingers 600 half the finger step's budget
  --contraction 0.25      a failed iteration shrinks the simplex to a
                          quarter (Torczon's factor, default a half)
  --speculative           Torczon's speculative batches (3n points)

With --variants, a second table: the default against the settings of
VARIANT_SETTINGS over five sequences of each kind, the table's own and
four more (the paper sequence with 0.5 mm depth noise, seeds 1-4; the
palm motion with 0.5 mm noise, seeds 1-2, and at 8 mm + 4 deg and 12 mm
+ 6 deg a frame): one run of a tracker that drifts from a frame on can
move its sequence's mean by millimetres, so a lever is judged on the
five's means.

With --contraction, a fourth table: the default (Torczon's contraction
factor 0.5) against --contraction 0.25, over the variants' ten sequences
and five more noise seeds of each kind (paper 5-9, palm motion 3-7), and
the VGA table's five and six more (the paper's sequence, seeds 3-4; the
palm motion, seeds 2-5).

With --vga, a third table: the default against --score-pixels 0 (every
pixel) on five sequences seen by a 640x480 camera (`httrack synth --camera
kinect1`: the paper's sequence, with 0.5 mm noise, seeds 1-2, the palm
motion, and the palm motion with noise, seed 1), whose hand the default
scores on every other pixel.

With --try OPTIONS (repeatable; one string of `httrack track` options),
only a try table: the default against each OPTIONS over the fourth
table's 31 sequences, printed and never written to a doc: how a lever not
in the tables above is weighed (docs/benchmarks.md, "Measured and not
kept").

usage: evals_experiment.py [--frames N] [--out DIR] [--variants] [--vga] [--contraction]
                           [--no-main-table] [--doc docs/benchmarks.md]
       evals_experiment.py --try "--alternation-tol 0.02" [--try ...] [--frames N] [--out DIR]
  --frames N   frames of each sequence (default 100)
  --out DIR    sequences and runs (default build/evals)
  --variants   also the second table ("<!-- evals-variants-table -->")
  --vga        also the third table ("<!-- evals-vga-table -->")
  --contraction  also the fourth ("<!-- evals-contraction-table -->")
  --no-main-table  leave the first table out (with --variants, --vga or
               --contraction)
  --try OPTS   the try table alone (above), the default and OPTS
  --doc F      write the tables into F (docs/benchmarks.md) between their
               "<!-- evals-table -->" markers (--readme F: the old name)
Needs only the standard library and build/tools/httrack (--httrack PATH).
"""
import argparse
import csv
import json
import os
import shlex

from tool_common import ROOT, default_httrack, run_checked, add_doc_option, write_between

SETTINGS = [
    ("default", []),
    ("--palm-first", ["--palm-first"]),
    ("--alternations 3", ["--alternations", "3"]),
    ("--alternations 2", ["--alternations", "2"]),
    ("--size-tol 0.03125", ["--size-tol", "0.03125"]),
    ("--size-tol-max 0.0625", ["--size-tol-max", "0.0625"]),
    ("--max-evals-fingers 600", ["--max-evals-fingers", "600"]),
    ("--contraction 0.25", ["--contraction", "0.25"]),
    ("--speculative", ["--speculative"]),
]
SEQUENCES = [("paper", "paper sequence", []),
             ("motion", "palm motion 10 mm + 5 deg / frame",
              ["--motion-mm", "10", "--motion-deg", "5"])]
MOTION = ["--motion-mm", "10", "--motion-deg", "5"]
NOISE = ["--noise", "0.5", "--seed"]
# --variants: five sequences of each kind (the first the table's own)
VARIANTS = [("paper", "paper sequence, 5 sequences",
             [("paper", None)] + [("paper-n%d" % i, NOISE + [str(i)]) for i in range(1, 5)]),
            ("motion", "palm motion, 5 sequences",
             [("motion", None), ("motion-n1", MOTION + NOISE + ["1"]),
              ("motion-n2", MOTION + NOISE + ["2"]),
              ("motion-8", ["--motion-mm", "8", "--motion-deg", "4"]),
              ("motion-12", ["--motion-mm", "12", "--motion-deg", "6"])])]
VARIANT_SETTINGS = [("default", []), ("--size-tol-max 0.0625", ["--size-tol-max", "0.0625"]),
                    ("--size-tol-max 0.03125", ["--size-tol-max", "0.03125"])]
# --vga: the same hand and motions seen by a 640x480 camera (fx 588), whose
# hand (about 12000 pixels) the default scores on every other pixel
KINECT = ["--camera", "kinect1"]
VGA = [("vga", "640x480, 5 sequences",
        [("vga", KINECT), ("vga-n1", KINECT + NOISE + ["1"]), ("vga-n2", KINECT + NOISE + ["2"]),
         ("vga-motion", KINECT + MOTION), ("vga-motion-n1", KINECT + MOTION + NOISE + ["1"])])]
VGA_SETTINGS = [("default", []), ("--score-pixels 0", ["--score-pixels", "0"])]
# --contraction: Torczon's contraction factor, over more sequences of each
# kind (the variants' and the VGA table's, and more noise seeds of each)
PAPER_MORE = [("paper-n%d" % k, NOISE + [str(k)]) for k in range(5, 10)]
MOTION_MORE = [("motion-n%d" % k, MOTION + NOISE + [str(k)]) for k in range(3, 8)]
VGA_MORE = ([("vga-n%d" % k, KINECT + NOISE + [str(k)]) for k in (3, 4)] +
            [("vga-motion-n%d" % k, KINECT + MOTION + NOISE + [str(k)]) for k in range(2, 6)])
CONTRACTION = [("paper", "paper sequence, 10 sequences", VARIANTS[0][2] + PAPER_MORE),
               ("motion", "palm motion, 10 sequences", VARIANTS[1][2] + MOTION_MORE),
               ("vga", "640x480, 11 sequences", VGA[0][2] + VGA_MORE)]
CONTRACTION_SETTINGS = [("default", []), ("--contraction 0.25", ["--contraction", "0.25"])]


def run_label(seq, label):
    return "run-%s-%s" % (seq, label.strip("-").replace(" ", "-"))


def track_and_eval(ht, seq_dir, run, opts):
    """Tracks seq_dir into run with opts; returns (evaluations a frame, s a
    frame, the eval summary)."""
    run_checked([ht, "track", "-q", "--force", seq_dir, "-o", run] + opts)
    run_checked([ht, "eval", run, seq_dir])
    ev = json.load(open(os.path.join(run, "eval.json")))["summary"]
    st = list(csv.DictReader(open(os.path.join(run, "stats.csv"))))
    n = len(st)
    spf = sum(float(r["t_total_s"]) for r in st) / n
    epf = sum(int(r["evals_palm"]) + int(r["evals_fingers"]) for r in st) / n
    return epf, spf, ev


def variants_table(ht, out, frames, groups=VARIANTS, settings=VARIANT_SETTINGS):
    lines = ["| sequences | setting | evaluations/frame | s/frame | middle PIP error (rad), "
             "each | keypoint error mean (mm), each | worst frame (mm), each | means: PIP, "
             "keypoints, worst |", "|---|---|---|---|---|---|---|---|"]
    for kind, name, seqs in groups:
        dirs = []
        for tag, synth_args in seqs:
            d = os.path.join(out, "seq-" + tag)
            if synth_args is None and not os.path.isdir(d):  # the first table's, not made
                synth_args = dict((q, x) for q, _, x in SEQUENCES)[tag]
            if synth_args is not None:
                run_checked([ht, "synth", "-q", "--force", "-o", d, "--frames", str(frames)] +
                            synth_args)
            dirs.append((tag, d))
        for label, opts in settings:
            rows = [track_and_eval(ht, d, os.path.join(out, run_label(tag, label)), opts)
                    for tag, d in dirs]
            k = len(rows)
            pip = [r[2]["middle_pip_error_rad"] for r in rows]
            mean = [r[2]["keypoint_error_mean_mm"] for r in rows]
            worst = [r[2]["keypoint_error_max_mm"] for r in rows]
            lines.append("| %s | %s | %.0f | %.3f | %s | %s | %s | %.4f, %.2f, %.1f |" % (
                name, "`%s`" % label if label != "default" else "default",
                sum(r[0] for r in rows) / k, sum(r[1] for r in rows) / k,
                " ".join("%.3f" % x for x in pip), " ".join("%.2f" % x for x in mean),
                " ".join("%.1f" % x for x in worst), sum(pip) / k, sum(mean) / k,
                sum(worst) / k))
            print(lines[-1], flush=True)
    return "\n".join(lines)


def try_table(ht, out, frames, tries, groups=CONTRACTION):
    """The default against `httrack track` with each string of tries (its
    options, split as a shell would), over groups' sequences."""
    settings = [("default", [])] + [(t, shlex.split(t)) for t in tries]
    return variants_table(ht, out, frames, groups, settings)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "evals"))
    ap.add_argument("--httrack", default=default_httrack())
    ap.add_argument("--variants", action="store_true")
    ap.add_argument("--vga", action="store_true")
    ap.add_argument("--contraction", action="store_true")
    ap.add_argument("--no-main-table", action="store_true")
    ap.add_argument("--try", dest="tries", action="append", default=[], metavar="OPTIONS")
    add_doc_option(ap)
    a = ap.parse_args()
    ht = a.httrack
    os.makedirs(a.out, exist_ok=True)
    if a.tries:
        if a.variants or a.vga or a.contraction or a.doc:
            ap.error("--try makes its own table alone: no --variants, --vga, --contraction "
                     "or --doc with it")
        print(try_table(ht, a.out, a.frames, a.tries))
        return
    if not a.no_main_table:
        text = main_table(ht, a.out, a.frames)
        print(text)
        if a.doc:
            write_between(a.doc, "evals-table", text)
    if a.variants:
        vt = variants_table(ht, a.out, a.frames)
        print(vt)
        if a.doc:
            write_between(a.doc, "evals-variants-table", vt)
    if a.vga:
        vt = variants_table(ht, a.out, a.frames, VGA, VGA_SETTINGS)
        print(vt)
        if a.doc:
            write_between(a.doc, "evals-vga-table", vt)
    if a.contraction:
        vt = variants_table(ht, a.out, a.frames, CONTRACTION, CONTRACTION_SETTINGS)
        print(vt)
        if a.doc:
            write_between(a.doc, "evals-contraction-table", vt)


def main_table(ht, out, frames):
    """The first table: every setting of SETTINGS on both SEQUENCES."""
    lines = ["| sequence | setting | evaluations/frame | s/frame | middle PIP error (rad) | "
             "keypoint error mean (mm) | worst frame (mm) |", "|---|---|---|---|---|---|---|"]
    for seq, seq_name, synth_args in SEQUENCES:
        seq_dir = os.path.join(out, "seq-" + seq)
        run_checked([ht, "synth", "-q", "--force", "-o", seq_dir, "--frames", str(frames)] +
                    synth_args)
        for label, opts in SETTINGS:
            run = os.path.join(out, run_label(seq, label))
            epf, spf, ev = track_and_eval(ht, seq_dir, run, opts)
            lines.append("| %s | %s | %.0f | %.3f | %.4f | %.2f | %.1f |" % (
                seq_name, "`%s`" % label if label != "default" else "default", epf, spf,
                ev["middle_pip_error_rad"], ev["keypoint_error_mean_mm"],
                ev["keypoint_error_max_mm"]))
            print(lines[-1], flush=True)
    return "\n".join(lines)


if __name__ == "__main__":
    main()
