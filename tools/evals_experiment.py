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
  --max-evals-fingers 600 half the finger step's budget
  --speculative           Torczon's speculative batches (3n points)

usage: evals_experiment.py [--frames N] [--out DIR] [--doc docs/benchmarks.md]
  --frames N   frames of each sequence (default 100)
  --out DIR    sequences and runs (default build/evals)
  --doc F      write the table into F (docs/benchmarks.md) between its
               "<!-- evals-table -->" markers (--readme F: the old name)
Needs only the standard library and build/tools/httrack (--httrack PATH).
"""
import argparse
import csv
import json
import os

from tool_common import ROOT, default_httrack, run_checked, add_doc_option, write_between

SETTINGS = [
    ("default", []),
    ("--palm-first", ["--palm-first"]),
    ("--alternations 3", ["--alternations", "3"]),
    ("--alternations 2", ["--alternations", "2"]),
    ("--size-tol 0.03125", ["--size-tol", "0.03125"]),
    ("--max-evals-fingers 600", ["--max-evals-fingers", "600"]),
    ("--speculative", ["--speculative"]),
]
SEQUENCES = [("paper", "paper sequence", []),
             ("motion", "palm motion 10 mm + 5 deg / frame",
              ["--motion-mm", "10", "--motion-deg", "5"])]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "evals"))
    ap.add_argument("--httrack", default=default_httrack())
    add_doc_option(ap)
    a = ap.parse_args()
    ht = a.httrack
    os.makedirs(a.out, exist_ok=True)
    lines = ["| sequence | setting | evaluations/frame | s/frame | middle PIP error (rad) | "
             "keypoint error mean (mm) | worst frame (mm) |", "|---|---|---|---|---|---|---|"]
    for seq, seq_name, synth_args in SEQUENCES:
        seq_dir = os.path.join(a.out, "seq-" + seq)
        run_checked([ht, "synth", "-q", "--force", "-o", seq_dir, "--frames", str(a.frames)] +
                    synth_args)
        for label, opts in SETTINGS:
            run = os.path.join(a.out, "run-%s-%s" % (seq, label.strip("-").replace(" ", "-")))
            run_checked([ht, "track", "-q", "--force", seq_dir, "-o", run] + opts)
            run_checked([ht, "eval", run, seq_dir])
            ev = json.load(open(os.path.join(run, "eval.json")))["summary"]
            st = list(csv.DictReader(open(os.path.join(run, "stats.csv"))))
            n = len(st)
            spf = sum(float(r["t_total_s"]) for r in st) / n
            epf = sum(int(r["evals_palm"]) + int(r["evals_fingers"]) for r in st) / n
            lines.append("| %s | %s | %.0f | %.3f | %.4f | %.2f | %.1f |" % (
                seq_name, "`%s`" % label if label != "default" else "default", epf, spf,
                ev["middle_pip_error_rad"], ev["keypoint_error_mean_mm"],
                ev["keypoint_error_max_mm"]))
            print(lines[-1], flush=True)
    text = "\n".join(lines)
    print(text)
    if a.doc:
        write_between(a.doc, "evals-table", text)


if __name__ == "__main__":
    main()
