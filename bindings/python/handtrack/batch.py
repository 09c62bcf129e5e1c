"""Tracking a whole dataset, one Dask task per sequence.

    python -m handtrack.batch DATASET_DIR -o OUT [--workers N | --scheduler ADDRESS]
                              [httrack track options...]

Each sequence folder under DATASET_DIR (a folder with a depth/ folder) is
one task: its frames depend on each other, the sequences do not. A task runs
`httrack track SEQ -o OUT/<name> -q [options]`, so OUT/<name>/ holds exactly
what `httrack track` writes (poses.csv, keypoints.csv, stats.csv, run.json),
byte for byte but the stats' times. The tasks run on a dask.distributed
LocalCluster (one single-threaded worker process per core, or --workers N)
or on the cluster whose scheduler --scheduler names (its workers then need
httrack and the same paths).

The CLI is found through $HANDTRACK_CLI (then the only place tried), else
beside the library of a build tree (<build>/tools/httrack for
<build>/src/libhandtrack.so) or of an install (<prefix>/bin/httrack), else
on PATH; the error lists every place tried.

Resuming: a sequence whose results are complete is skipped. Complete means:
OUT/<name>/run.json names this sequence and F frames, and poses.csv,
keypoints.csv and stats.csv each hold F rows, each line ended. Anything
else is continued with `httrack track --resume`, which checks run.json and
gives, bit for bit, the files of a run that was never stopped. --force
tracks every sequence again. OUT/batch.json keeps the track options, and a
later run with other options is refused unless --force.

OUT/summary.csv (and the table printed) has one row a sequence: status,
frames, s/frame (the tracker's mean t_total_s), the task's wall time and,
where the sequence has keypoints.csv and poses.csv, the errors that `httrack
eval` prints: mean and worst keypoint error, frames whose largest keypoint
error is under 20 mm, mean middle-PIP error. A sequence that fails is
reported with httrack's message and the others go on; the exit status is 1
when any failed (2 when httrack refused the options of every one that did).

Needs dask.distributed: pip install 'bindings/python[batch]'.
"""

import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import time

import numpy as np

EPILOG = """\
DATASET_DIR comes first. httrack track options (everything batch does not
know) go to each run, e.g. --cost d2 --frames 50 --camera sr300; -o,
--force and --resume are batch's own.

example:
  for i in 1 2 3 4; do httrack synth -o data/s$i -n 30 --motion-mm $i; done
  python -m handtrack.batch data -o out                 # one worker per core
  python -m handtrack.batch data -o out --workers 2 --cost d2
  python -m handtrack.batch data -o out --scheduler tcp://HOST:8786
  # ^C, then the same command again: complete sequences are skipped
"""

# the columns of stats.csv that are wall-clock times, the only ones that
# differ between two runs of the same sequence
TIME_COLUMNS = ("t_segment_s", "t_volume_s", "t_render_s", "t_cost_s", "t_optimizer_s",
                "t_total_s")

SUMMARY_COLUMNS = ("sequence", "status", "frames", "s_per_frame", "wall_s", "kp_mean_mm",
                   "kp_max_mm", "under_20mm", "middle_pip_rad", "message")

_OWN_TRACK_OPTIONS = ("-o", "--output", "--force", "--resume")


class BatchError(Exception):
    """A reason the batch cannot start; .code is the exit status."""

    def __init__(self, message, code=1):
        super().__init__(message)
        self.code = code


# ---- finding httrack -------------------------------------------------------

def cli_candidates(environ=None):
    """Where httrack is looked for, in order: a list of (place, path)."""
    environ = os.environ if environ is None else environ
    env = environ.get("HANDTRACK_CLI")
    if env:
        return [("HANDTRACK_CLI", env)]
    out = []
    lib = None
    try:
        import handtrack

        lib = handtrack.library_path
    except Exception as e:  # the library itself cannot be found: say so
        out.append(("beside the library", "(libhandtrack not loaded: %s)"
                    % str(e).splitlines()[0]))
    if lib and os.sep in lib:
        top = os.path.dirname(os.path.dirname(os.path.realpath(lib)))
        out.append(("beside the library (build tree)", os.path.join(top, "tools", "httrack")))
        out.append(("beside the library (install)", os.path.join(top, "bin", "httrack")))
    elif lib:
        out.append(("beside the library", "(%s, loaded by the system loader: no folder)" % lib))
    out.append(("PATH", shutil.which("httrack") or "(no httrack on PATH)"))
    return out


def find_cli(environ=None):
    """The httrack executable, or BatchError listing every place tried."""
    tried = cli_candidates(environ)
    for place, path in tried:
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    raise BatchError("cannot find httrack; tried, in order:\n%s\nSet HANDTRACK_CLI to the full "
                     "path of httrack (e.g. build/tools/httrack)." % "\n".join(
                         "  %s: %s%s" % (place, path, "" if path.startswith("(") else
                                         " (no such executable)") for place, path in tried))


# ---- the dataset and its results ------------------------------------------

def find_sequences(dataset):
    """The sequence folders under dataset, sorted by name: (name, path)."""
    if not os.path.isdir(dataset):
        raise BatchError("DATASET_DIR %s: no such folder (it comes first, before httrack "
                         "track's options)" % dataset)
    if os.path.isdir(os.path.join(dataset, "depth")):
        raise BatchError("%s is a sequence itself (it has depth/): give the folder that holds "
                         "the sequences, or run httrack track on it" % dataset, 2)
    seqs = [(n, os.path.join(dataset, n)) for n in sorted(os.listdir(dataset))
            if os.path.isdir(os.path.join(dataset, n, "depth"))]
    if not seqs:
        raise BatchError("%s holds no sequence folder (a folder with depth/ in it)" % dataset)
    return seqs


def _data_rows(path):
    """Data rows of a CSV with a header, or None when its last line is cut
    short (a run killed while writing it) or the file is not there."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError:
        return None
    if not data or not data.endswith(b"\n"):
        return None
    return data.count(b"\n") - 1


def result_state(seq_dir, out_dir):
    """"absent" (nothing there), "complete" (see the module's text) or
    "partial"."""
    if not os.path.isdir(out_dir) or not os.listdir(out_dir):
        return "absent"
    try:
        with open(os.path.join(out_dir, "run.json")) as f:
            run = json.load(f)
        frames = int(run["frames"])
        same_seq = os.path.realpath(run["sequence"]) == os.path.realpath(seq_dir)
    except (OSError, ValueError, KeyError, TypeError):
        return "partial"
    if not same_seq:
        return "partial"
    for name in ("poses.csv", "keypoints.csv", "stats.csv"):
        if _data_rows(os.path.join(out_dir, name)) != frames:
            return "partial"
    return "complete"


def _read_table(path):
    """A CSV with a header as (header, float array (n, columns)); text
    cells (the status) are NaN."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    arr = np.full((len(body), len(header)), np.nan)
    for i, r in enumerate(body):
        for j, v in enumerate(r[:len(header)]):
            try:
                arr[i, j] = float(v)
            except ValueError:
                pass
    return header, arr, body


def sequence_summary(seq_dir, out_dir):
    """The summary row of a result: frames, s/frame, failed frames and,
    with a ground truth, the errors `httrack eval` prints."""
    header, stats, body = _read_table(os.path.join(out_dir, "stats.csv"))
    col = {n: i for i, n in enumerate(header)}
    row = {"frames": len(body)}
    if len(body):
        row["s_per_frame"] = float(np.mean(stats[:, col["t_total_s"]]))
    row["failed_frames"] = sum(1 for r in body if r[col["status"]] not in ("HT_OK",
                                                                           "HT_ERR_NO_HAND"))
    gt_kp = os.path.join(seq_dir, "keypoints.csv")
    gt_poses = os.path.join(seq_dir, "poses.csv")
    if len(body) and os.path.exists(gt_kp):
        kh, kp, _ = _read_table(os.path.join(out_dir, "keypoints.csv"))
        _, gk, _ = _read_table(gt_kp)
        frames = kp[:, 0].astype(int)
        if len(gk) and frames.max() < len(gk):
            # frame numbers index the ground truth (a --frames A:B result)
            gk = gk[frames]
            err = np.linalg.norm((kp[:, 1:] - gk[:, 1:]).reshape(len(kp), -1, 3), axis=2)
            row["kp_mean_mm"] = float(err.mean())
            row["kp_max_mm"] = float(err.max())
            row["under_20mm"] = float(np.mean(err.max(axis=1) < 20.0))
            if os.path.exists(gt_poses):
                ph, p, _ = _read_table(os.path.join(out_dir, "poses.csv"))
                _, gp, _ = _read_table(gt_poses)
                if len(gp) > frames.max():
                    j = ph.index("middle_pip_flex")
                    row["middle_pip_rad"] = float(np.mean(np.abs(p[:, j] - gp[frames, j])))
    return row


# ---- one task ---------------------------------------------------------------

def track_sequence(name, seq_dir, out_dir, track_args, cli, mode):
    """The task: `httrack track` on one sequence (mode: "new", "force" or
    "resume"). Runs on a worker; returns a dict (never raises for a failed
    run: rc and httrack's output say what happened)."""
    t0 = time.perf_counter()
    res = {"sequence": name, "seq_dir": seq_dir, "out_dir": out_dir, "mode": mode}
    if not (os.path.isfile(cli) and os.access(cli, os.X_OK)):
        try:  # another machine's worker: its own httrack
            cli = find_cli()
        except BatchError as e:
            return dict(res, rc=None, stdout="", stderr=str(e), wall_s=0.0)
    cmd = [cli, "track", seq_dir, "-o", out_dir, "-q"] + list(track_args)
    if mode in ("force", "resume"):
        cmd.append("--" + mode)
    p = subprocess.run(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, text=True)
    return dict(res, rc=p.returncode, stdout=p.stdout, stderr=p.stderr, cmd=cmd,
                wall_s=time.perf_counter() - t0)


# ---- the batch --------------------------------------------------------------

class Progress:
    """A bar over sequences on a terminal; one line a sequence otherwise."""

    def __init__(self, total, quiet=False, stream=None):
        self.total, self.done, self.failed = total, 0, 0
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.t0 = time.perf_counter()

    def update(self, row):
        self.done += 1
        self.failed += row["status"] == "failed"
        if self.quiet:
            return
        el = time.perf_counter() - self.t0
        if self.tty:
            w = 30
            k = w * self.done // self.total
            print("\rbatch: [%s%s] %d/%d sequences, %d failed, %.0f s" % (
                "#" * k, "." * (w - k), self.done, self.total, self.failed, el), end="",
                file=self.stream, flush=True)
            if self.done == self.total:
                print(file=self.stream)
        else:
            print("batch: %d/%d %s %s (%.0f s)" % (self.done, self.total, row["sequence"],
                                                   row["status"], el), file=self.stream,
                  flush=True)
        if row["status"] == "failed":
            msg = row.get("message", "")
            print("%sbatch: %s failed: %s" % ("\n" if self.tty and self.done < self.total
                                             else "", row["sequence"], msg),
                  file=self.stream, flush=True)


def _row_of(task, seq_dir, out_dir):
    """The summary row of a finished task (or of a skipped sequence when
    task is None)."""
    row = {"sequence": os.path.basename(out_dir)}
    if task is not None:
        row["wall_s"] = task["wall_s"]
    ok = task is None or task["rc"] == 0
    if task is not None and task["rc"] is None:
        return dict(row, status="failed", message=task["stderr"].strip())
    if os.path.exists(os.path.join(out_dir, "stats.csv")):
        try:
            row.update(sequence_summary(seq_dir, out_dir))
        except (OSError, ValueError, KeyError, IndexError) as e:
            row.setdefault("message", "cannot read the results: %s" % e)
            ok = False
    if task is None:
        row["status"] = "skipped"
        if row.get("failed_frames"):
            row.update(status="failed", message="complete, with %d failed frames (an earlier "
                                                "run)" % row["failed_frames"])
        return row
    if ok:
        row["status"] = "done" if task["mode"] != "resume" else "resumed"
        return row
    lines = [ln for ln in task["stderr"].strip().splitlines() if ln.strip()]
    msg = "; ".join(lines[-3:]) or "httrack track exited %s" % task["rc"]
    return dict(row, status="failed", rc=task["rc"], message=msg)


def _fmt(v, spec):
    return "" if v is None else spec % v


def format_table(rows):
    head = ("sequence", "status", "frames", "s/frame", "wall s", "kp mean", "kp max",
            "<20mm", "mid PIP")
    body = [(r["sequence"], r["status"], _fmt(r.get("frames"), "%d"),
             _fmt(r.get("s_per_frame"), "%.3f"), _fmt(r.get("wall_s"), "%.1f"),
             _fmt(r.get("kp_mean_mm"), "%.1f mm"), _fmt(r.get("kp_max_mm"), "%.1f mm"),
             _fmt(None if r.get("under_20mm") is None else 100 * r["under_20mm"], "%.0f%%"),
             _fmt(r.get("middle_pip_rad"), "%.3f rad")) for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(line, widths)).rstrip()
                     for line in [head] + body)


def write_summary(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SUMMARY_COLUMNS)
        for r in rows:
            w.writerow(["" if r.get(k) is None else
                        ("%.6g" % r[k] if isinstance(r[k], float) else r[k])
                        for k in SUMMARY_COLUMNS])


def _check_options(out, track_args, force):
    path = os.path.join(out, "batch.json")
    if os.path.exists(path) and not force:
        try:
            with open(path) as f:
                was = json.load(f).get("track_options")
        except (OSError, ValueError) as e:
            raise BatchError("%s: %s; --force starts over" % (path, e))
        if was != list(track_args):
            raise BatchError("%s holds results tracked with the options %s, not %s: --force "
                             "tracks them all again, or choose another -o"
                             % (out, " ".join(was) or "(none)",
                                " ".join(track_args) or "(none)"), 2)
    with open(path, "w") as f:
        json.dump({"track_options": list(track_args)}, f, indent=1)
        f.write("\n")


def run_batch(dataset, out, track_args=(), workers=None, scheduler=None, force=False,
              quiet=False, cli=None, stream=None):
    """Tracks every sequence of dataset into out/<name>/. Returns the
    summary rows (dicts, SUMMARY_COLUMNS), in the sequences' order."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise BatchError("the batch needs dask.distributed (%s); install it with "
                         "pip install 'bindings/python[batch]'" % e)
    for a in track_args:
        if a.split("=", 1)[0] in _OWN_TRACK_OPTIONS:
            raise BatchError("%s is batch's own: -o OUT is where the results go, a complete "
                             "result is skipped and a partial one resumed; --force tracks all "
                             "again" % a, 2)
    seqs = find_sequences(dataset)
    real_out = os.path.realpath(out)
    for name, path in [("DATASET_DIR", dataset)] + list(seqs):
        rp = os.path.realpath(path)
        if real_out == rp or real_out.startswith(rp + os.sep):
            if name == "DATASET_DIR" and real_out != rp:
                continue  # OUT inside the dataset but in no sequence is fine
            raise BatchError("OUT %s may not be %s or inside a sequence" % (out, path), 2)
    cli = cli or find_cli()
    os.makedirs(out, exist_ok=True)
    _check_options(out, track_args, force)

    todo, rows = [], {}
    for name, path in seqs:
        o = os.path.join(out, name)
        state = "absent" if force else result_state(path, o)
        if state == "complete":
            rows[name] = _row_of(None, path, o)
        else:
            mode = "force" if force and os.path.isdir(o) else (
                "resume" if state == "partial" else "new")
            todo.append((name, path, o, mode))
    bar = Progress(len(seqs), quiet=quiet, stream=stream)
    for name in rows:
        bar.update(rows[name])
    if todo:
        if scheduler:
            cluster, client = None, Client(scheduler)
        else:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=min(n, len(todo)), threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=40)
            client = Client(cluster)
        try:
            futures = {client.submit(track_sequence, name, os.path.abspath(path),
                                     os.path.abspath(o), list(track_args), cli, mode,
                                     key="track-%s-%d" % (name, i), pure=False): (name, path, o)
                       for i, (name, path, o, mode) in enumerate(todo)}
            for fut in as_completed(futures):
                name, path, o = futures[fut]
                try:
                    task = fut.result()
                    row = _row_of(task, path, o)
                except Exception as e:  # the worker died, or the task could not run
                    row = {"sequence": name, "status": "failed",
                           "message": "%s: %s" % (type(e).__name__, e)}
                rows[name] = row
                bar.update(row)
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    ordered = [rows[name] for name, _ in seqs]
    write_summary(os.path.join(out, "summary.csv"), ordered)
    return ordered


def build_parser():
    p = argparse.ArgumentParser(
        prog="python -m handtrack.batch",
        usage="python -m handtrack.batch DATASET_DIR -o OUT [--workers N | --scheduler ADDRESS] "
              "[--force] [httrack track options...]",
        description="Tracks every sequence folder of DATASET_DIR with `httrack track`, one Dask "
                    "task a sequence, into OUT/<name>/ (exactly what httrack track writes), "
                    "and writes OUT/summary.csv: frames, s/frame and, where the sequence has a "
                    "ground truth, the keypoint and middle-PIP errors. Complete results are "
                    "skipped, interrupted ones resumed (httrack track --resume). Exit status 1 "
                    "when a sequence failed (the others still run), 2 on misuse.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter,
        allow_abbrev=False)  # --f... is httrack's (--frames, --fd-weight), not --force
    p.add_argument("dataset", metavar="DATASET_DIR",
                   help="a folder of sequence folders (each with depth/, camera.json, ...)")
    p.add_argument("-o", "--output", required=True, metavar="OUT",
                   help="results folder: OUT/<sequence>/, OUT/summary.csv, OUT/batch.json")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes of the local cluster, 1 thread each (default: one "
                        "per core, at most one per sequence)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="use the running Dask cluster of this scheduler (tcp://host:8786) "
                        "instead of a local one")
    p.add_argument("--force", action="store_true",
                   help="track every sequence again, replacing its results")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress, only the table")
    return p


def main(argv=None):
    parser = build_parser()
    args, track_args = parser.parse_known_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error("--workers is at least 1, not %d" % args.workers)
    if args.workers is not None and args.scheduler:
        parser.error("--workers and --scheduler exclude each other (the scheduler's cluster "
                     "has its own workers)")
    if track_args[:1] == ["--"]:
        track_args = track_args[1:]
    try:
        rows = run_batch(args.dataset, args.output, track_args, workers=args.workers,
                         scheduler=args.scheduler, force=args.force, quiet=args.quiet)
    except BatchError as e:
        print("batch: %s" % e, file=sys.stderr)
        return e.code
    except KeyboardInterrupt:
        print("\nbatch: interrupted; the same command again resumes", file=sys.stderr)
        return 130
    print(format_table(rows))
    failed = [r["sequence"] for r in rows if r["status"] == "failed"]
    print("batch: %d sequences, %d tracked, %d skipped, %d failed%s; %s" % (
        len(rows), sum(r["status"] in ("done", "resumed") for r in rows),
        sum(r["status"] == "skipped" for r in rows), len(failed),
        " (%s)" % ", ".join(failed) if failed else "",
        os.path.join(args.output, "summary.csv")))
    if failed and all(r.get("rc") == 2 for r in rows if r["status"] == "failed"):
        return 2  # httrack refused the options: the same misuse in every run
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
