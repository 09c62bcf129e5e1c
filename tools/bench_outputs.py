#!/usr/bin/env python3
"""What seeing, sharing and scaling a run costs (issue 16), measured.

Synthesizes one sequence of --frames frames (the paper's, with palm motion)
and tracks it, then times, wall clock, each as the README runs it:
  - `httrack overlay` writing the PNGs alone, with `--video NAME.mp4`
    (ffmpeg, H.264) and with `--video NAME.gif` (giflib), and the files'
    sizes;
  - `python -m handtrack.record` of the run (Rerun), and the recording's
    size;
  - a dataset of --sequences copies of a shorter sequence (--seq-frames
    frames each) tracked one by one with `httrack track`, then by
    `python -m handtrack.batch` on 1 and on 2 workers (Dask LocalCluster),
    each batch's results compared byte for byte with the one-by-one run's
    poses.csv.
Each timing is the best of --reps runs (batch: one run each). Prints one
markdown table; --doc docs/benchmarks.md writes it between the
"<!-- outputs-table -->" markers.

usage: bench_outputs.py [--frames N] [--sequences K] [--seq-frames M]
                        [--reps R] [--out DIR] [--doc FILE]
Needs build/tools/httrack (--httrack PATH) and, for the recording and the
batch, the venv's rerun-sdk and dask (bindings/python/requirements-dev.txt).
"""
import argparse
import os
import shutil
import subprocess
import sys
import time

from tool_common import ROOT, add_doc_option, default_httrack, run_checked, write_between


def timed(cmd, env=None, reps=1):
    """The best wall time (s) of reps runs of cmd, which must succeed."""
    best = None
    for _ in range(reps):
        t0 = time.perf_counter()
        r = subprocess.run(cmd, capture_output=True, text=True, env=env)
        dt = time.perf_counter() - t0
        if r.returncode != 0:
            sys.exit("bench_outputs.py: %s failed (%d): %s" % (" ".join(cmd), r.returncode,
                                                               r.stderr.strip()))
        best = dt if best is None else min(best, dt)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--sequences", type=int, default=50)
    ap.add_argument("--seq-frames", type=int, default=4)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--out", default=os.path.join(ROOT, "build", "outputs"))
    ap.add_argument("--httrack", default=default_httrack())
    add_doc_option(ap)
    a = ap.parse_args()
    ht, out, py = a.httrack, a.out, sys.executable
    env = dict(os.environ, HANDTRACK_CLI=os.path.abspath(ht))
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(out)
    seq, res = os.path.join(out, "seq"), os.path.join(out, "run")
    run_checked([ht, "synth", "-q", "-o", seq, "-n", str(a.frames), "--motion-mm", "6"])
    run_checked([ht, "track", "-q", seq, "-o", res])
    n = a.frames
    rows = []

    pics = os.path.join(out, "pics")
    t_png = timed([ht, "overlay", "-q", seq, res, "-o", pics], reps=a.reps)
    rows.append(("`httrack overlay` PNGs alone", n, t_png, None))
    for ext in ("mp4", "gif"):
        video = os.path.join(out, "run." + ext)
        t = timed([ht, "overlay", "-q", seq, res, "-o", pics, "--video", video, "--fps", "30"],
                  reps=a.reps)
        rows.append(("the same with `--video run.%s`" % ext, n, t, os.path.getsize(video)))
    rrd = os.path.join(out, "run.rrd")
    t = timed([py, "-m", "handtrack.record", seq, res, "-o", rrd, "-q"], env=env, reps=a.reps)
    rows.append(("`python -m handtrack.record`", n, t, os.path.getsize(rrd)))

    # a dataset of K copies of one short sequence
    short = os.path.join(out, "short")
    run_checked([ht, "synth", "-q", "-o", short, "-n", str(a.seq_frames), "--motion-mm", "6"])
    data = os.path.join(out, "dataset")
    os.makedirs(data)
    names = ["s%02d" % k for k in range(a.sequences)]
    for name in names:
        shutil.copytree(short, os.path.join(data, name))
    one = os.path.join(out, "one-by-one")
    t0 = time.perf_counter()
    for name in names:
        run_checked([ht, "track", "-q", os.path.join(data, name), "-o", os.path.join(one, name)])
    t_one = time.perf_counter() - t0
    k, f = a.sequences, a.sequences * a.seq_frames
    rows.append(("%d sequences, `httrack track` one by one" % k, f, t_one, None))
    for workers in (1, 2):
        dst = os.path.join(out, "batch-%d" % workers)
        t = timed([py, "-m", "handtrack.batch", data, "-o", dst, "--workers", str(workers),
                   "-q"], env=env)
        same = all(open(os.path.join(dst, s, "poses.csv"), "rb").read() ==
                   open(os.path.join(one, s, "poses.csv"), "rb").read() for s in names)
        if not same:
            sys.exit("bench_outputs.py: the batch's poses differ from httrack track's")
        rows.append(("the same, `python -m handtrack.batch --workers %d` (poses identical)"
                     % workers, f, t, None))

    lines = ["| what | frames | wall time (s), best of %d | s a frame | file size |" % a.reps,
             "|---|---|---|---|---|"]
    for what, frames, t, size in rows:
        lines.append("| %s | %d | %.2f | %.3f | %s |" % (
            what, frames, t, t / frames, "%.0f KB" % (size / 1024) if size else ""))
    lines.append("")
    lines.append("Batch rows: one run each. Machine: %d cores (os.cpu_count())."
                 % os.cpu_count())
    text = "\n".join(lines)
    print(text)
    if a.doc:
        write_between(a.doc, "outputs-table", text)


if __name__ == "__main__":
    main()
