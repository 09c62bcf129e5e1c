"""A 3D recording of a tracking run, for the Rerun viewer.

    python -m handtrack.record SEQ RESULT -o run.rrd
    rerun run.rrd

SEQ is a sequence folder and RESULT what `httrack track SEQ -o RESULT` wrote.
The recording has one timeline, "frame" (the sequence's frame numbers), and
these entities, in the camera frame (x right, y down, z forward, mm):

  world/camera            the camera's pinhole (static)
  world/observed          the observed points of each frame: its depth
                          back-projected with the camera, only the hand as the
                          tracker saw it (the sequence's mask/NNNNNN.png when
                          there is one, else ht_segment_hand() when the run
                          segmented, else the run's depth range)
  world/model             the model's surface at the fitted pose: its depth
                          rendered with the run's hand shape (ht_render_depth),
                          back-projected: the side the camera sees
  world/track/keypoints   the 21 fitted keypoints (RESULT/keypoints.csv)
  world/track/bones       and their bones, each finger a chain from the wrist
  world/truth/keypoints   the ground truth's, when SEQ has keypoints.csv
  world/truth/bones
  stats/<column>          time series of RESULT/stats.csv: cost, points,
                          evaluations, t_total_s, coverage_data, coverage_model
  error/keypoint_mean_mm  per-frame mean and largest keypoint error against
  error/keypoint_max_mm   the ground truth, when SEQ has keypoints.csv
  status                  a text line for each frame that was not tracked

Needs the Rerun SDK: pip install 'bindings/python[viewer]' (rerun-sdk).
"""

import argparse
import csv
import json
import os
import sys
import time

import numpy as np

#: bone j runs from keypoint parent(j) to j: each finger (4 keypoints in
#: KEYPOINT_NAMES order, thumb first) is a chain from the wrist (keypoint 0),
#: as `httrack overlay` draws them
BONES = [(0 if (j - 1) % 4 == 0 else j - 1, j) for j in range(1, 21)]

STAT_SERIES = ("cost", "points", "evaluations", "t_total_s", "coverage_data",
               "coverage_model")

# colours (RGB): as `httrack overlay`: the track green, the truth blue
C_OBSERVED = (150, 150, 160)
C_MODEL = (255, 140, 0)
C_TRACK = (0, 200, 0)
C_TRUTH = (40, 120, 255)

# run.json's "options" array (tools/cmd_track.c run_manifest()): 28 values,
# of which index 25 is the segmentation the run used (0 off, 1 on)
_RUN_OPTIONS_LEN = 28
_RUN_OPTION_SEGMENT = 25

EPILOG = """\
example:
  httrack synth -o seq -n 30 && httrack track seq -o out
  python -m handtrack.record seq out -o run.rrd
  rerun run.rrd          # the viewer, from the rerun-sdk package

Scrub the "frame" timeline to step through the sequence; world/ is the 3D
view, stats/ and error/ the time series. --frames A:B records only frames
A..B-1 of the result.
"""


class RecordError(Exception):
    """A reason the recording cannot be made (exit status 1)."""


def _import_rerun():
    try:
        import rerun as rr
    except ImportError as e:
        raise RecordError("the recording needs the Rerun SDK (%s); install it with "
                          "pip install 'bindings/python[viewer]' or pip install rerun-sdk" % e)
    return rr


def read_stats_csv(path):
    """RESULT/stats.csv as {frame number: {column: value}} (numbers as
    float, the status as text); {} when the file is not there."""
    if not os.path.exists(path):
        return {}
    out = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            try:
                frame = int(row["frame"])
            except (KeyError, TypeError, ValueError):
                continue  # a line cut short by a killed run
            vals = {}
            for k, v in row.items():
                if k in ("frame", None):
                    continue
                try:
                    vals[k] = float(v)
                except (TypeError, ValueError):
                    vals[k] = v
            if "evals_palm" in vals and "evals_fingers" in vals:
                vals["evaluations"] = vals["evals_palm"] + vals["evals_fingers"]
            out[frame] = vals
    return out


def _run_json(result):
    path = os.path.join(result, "run.json")
    if not os.path.exists(path):
        return None
    try:
        with open(path) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise RecordError("%s: %s" % (path, e))


def _shape_of_run(ht, result, run):
    """The hand shape the run tracked with: run.json's "shape" (every
    double of ht_hand_shape, in order), else RESULT/shape.json (--calibrate
    writes it), else the default hand."""
    import ctypes

    from . import _ffi

    if run and isinstance(run.get("shape"), list):
        c = _ffi.HandShape_c()
        values = run["shape"]
        if len(values) * ctypes.sizeof(ctypes.c_double) == ctypes.sizeof(c):
            (ctypes.c_double * len(values)).from_buffer(c)[:] = [float(v) for v in values]
            return ht.HandShape._from_c(c)
    path = os.path.join(result, "shape.json")
    if os.path.exists(path):
        return ht.HandShape.read_json(path)
    return ht.HandShape()


def _sequence_of_run(ht, seq_dir, run):
    """The sequence read as the run read it: run.json's camera and depth
    format (so a run of --camera sr300 on a folder without camera.json is
    recorded as tracked), else the folder's own camera.json."""
    from . import _ffi

    if run and len(run.get("camera") or []) == 6 and len(run.get("depth") or []) == 4:
        w, h, fx, fy, cx, cy = run["camera"]
        enc, scale, dmin, dmax = run["depth"]
        names = {v: k for k, v in _ffi.DEPTH_ENCODINGS.items()}
        camera = ht.Camera(int(w), int(h), fx, fy, cx, cy)
        fmt = ht.DepthFormat(names.get(int(enc), "gray16"), scale)
        return ht.Sequence(seq_dir, camera=camera, depth_format=fmt), (dmin, dmax)
    seq = ht.Sequence(seq_dir)
    f = seq.depth_format
    return seq, (f.min_mm or 100.0, f.max_mm or 2000.0)


def _mask(ht, seq, i):
    path = os.path.join(seq.folder, "mask", "%06d.png" % i)
    if not os.path.exists(path):
        return None
    try:
        from PIL import Image  # only for sequences that ship masks
    except ImportError:
        raise RecordError("%s: reading mask files needs pillow (pip install pillow)" % path)
    m = np.asarray(Image.open(path).convert("L"))
    if m.shape != (seq.camera.height, seq.camera.width):
        raise RecordError("%s is %dx%d, the camera %dx%d" % (
            path, m.shape[1], m.shape[0], seq.camera.width, seq.camera.height))
    return m != 0


def observed_hand(ht, seq, i, segment, depth_range):
    """Frame i's depth as the tracker observed it: (uint16 depth, how)."""
    depth = seq[i]
    mask = _mask(ht, seq, i)
    if mask is not None:
        return np.where(mask, depth, 0).astype(np.uint16), "mask"
    if segment:
        try:
            hand, _ = ht.segment_hand(seq.camera, depth, depth_min_mm=depth_range[0],
                                      depth_max_mm=depth_range[1])
        except ht.HandtrackError:
            return np.zeros_like(depth), "segment (no hand)"
        return hand, "segment"
    return depth, "range"


def _bone_strips(kp):
    return [[kp[a], kp[b]] for a, b in BONES]


def _log_hand(rr, rec, path, kp, colour, radius_mm):
    rec.log(path + "/keypoints", rr.Points3D(kp, radii=radius_mm, colors=colour))
    rec.log(path + "/bones", rr.LineStrips3D(_bone_strips(kp), radii=radius_mm * 0.4,
                                             colors=colour))


def _parse_frames(arg):
    if arg is None:
        return 0, None
    try:
        if ":" not in arg:
            n = int(arg)
            if n < 1:
                raise ValueError
            return 0, n
        a, b = arg.split(":", 1)
        a = int(a) if a else 0
        b = int(b) if b else None
        if a < 0 or (b is not None and b <= a):
            raise ValueError
        return a, b
    except ValueError:
        raise argparse.ArgumentTypeError("--frames is N or A:B (frames A..B-1), not %r" % arg)


def record(seq_dir, result_dir, out_path, frames=None, segment="auto", blueprint=True,
           progress=None):
    """Writes the recording of RESULT (a run of `httrack track` on SEQ) to
    out_path (.rrd). frames: (A, B) to record frames A..B-1 only (B None:
    to the end). segment: "auto" (as the run did), "on" or "off". Returns a
    dict: frames, entities, bytes, seconds."""
    import handtrack as ht

    t0 = time.perf_counter()
    for what, d in (("SEQ", seq_dir), ("RESULT", result_dir)):
        if not os.path.isdir(d):
            raise RecordError("%s %s: no such folder" % (what, d))
    poses_csv = os.path.join(result_dir, "poses.csv")
    if not os.path.exists(poses_csv):
        raise RecordError("RESULT %s has no poses.csv: is it a folder that `httrack track` "
                          "wrote?" % result_dir)
    run = _run_json(result_dir)
    try:
        seq, depth_range = _sequence_of_run(ht, seq_dir, run)
    except (ht.HandtrackError, OSError, ValueError) as e:
        raise RecordError("SEQ %s: %s" % (seq_dir, e))
    try:
        first, poses = ht.read_poses_csv(poses_csv, with_first_frame=True)
        kfirst, kps = ht.read_keypoints_csv(os.path.join(result_dir, "keypoints.csv"),
                                            with_first_frame=True)
    except ht.HandtrackError as e:
        raise RecordError(str(e))
    if kfirst != first or len(kps) != len(poses):
        raise RecordError("%s: poses.csv has frames %d..%d, keypoints.csv %d..%d" % (
            result_dir, first, first + len(poses) - 1, kfirst, kfirst + len(kps) - 1))
    stats = read_stats_csv(os.path.join(result_dir, "stats.csv"))
    shape = _shape_of_run(ht, result_dir, run)
    if segment == "auto":
        opts = (run or {}).get("options") or []
        segment = (bool(opts[_RUN_OPTION_SEGMENT]) if len(opts) == _RUN_OPTIONS_LEN
                   else True)
    else:
        segment = segment == "on"

    a, b = frames if frames is not None else (0, None)
    lo = max(first, a)
    hi = first + len(poses) if b is None else min(first + len(poses), b)
    todo = list(range(lo, min(hi, len(seq))))
    if not todo:
        raise RecordError("no frame to record: RESULT holds frames %d..%d, SEQ %d frames, "
                          "--frames asks %s..%s" % (first, first + len(poses) - 1, len(seq), a,
                                                    "end" if b is None else b - 1))
    truth = seq.keypoints
    cam = seq.camera

    rr = _import_rerun()
    rec = rr.RecordingStream("handtrack")
    rec.save(out_path)
    if blueprint:
        import rerun.blueprint as rrb

        rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial3DView(name="hand", origin="world"),
                rrb.Vertical(rrb.TimeSeriesView(name="cost", origin="stats/cost"),
                             rrb.TimeSeriesView(name="keypoint error (mm)", origin="error"),
                             rrb.TimeSeriesView(name="stats", origin="stats")),
                column_shares=[3, 2]),
            collapse_panels=True))
    rec.log("world", rr.ViewCoordinates.RDF, static=True)
    rec.log("world/camera", rr.Pinhole(focal_length=[cam.fx, cam.fy],
                                       principal_point=[cam.cx, cam.cy],
                                       resolution=[cam.width, cam.height],
                                       image_plane_distance=100.0), static=True)

    entities = {"world/camera", "world/observed", "world/model", "world/track/keypoints",
                "world/track/bones"}
    with ht.Tracker(cam, shape) as tracker:
        for n, i in enumerate(todo):
            rec.set_time("frame", sequence=i)
            k = i - first
            if seq.has_frame(i):
                try:
                    hand, _ = observed_hand(ht, seq, i, segment, depth_range)
                    obs = cam.depth_to_points(hand, depth_range[0], depth_range[1])
                except ht.HandtrackError as e:
                    obs = np.zeros((0, 3), np.float32)
                    rec.log("status", rr.TextLog("frame %d: %s" % (i, e), level="WARN"))
                    entities.add("status")
            else:
                obs = np.zeros((0, 3), np.float32)
            rec.log("world/observed", rr.Points3D(obs, radii=1.0, colors=C_OBSERVED))
            model = tracker.render_depth(poses[k])[0]
            rec.log("world/model", rr.Points3D(cam.depth_to_points(model), radii=1.0,
                                               colors=C_MODEL))
            _log_hand(rr, rec, "world/track", kps[k], C_TRACK, 4.0)
            if truth is not None and i < len(truth):
                _log_hand(rr, rec, "world/truth", truth[i], C_TRUTH, 3.0)
                entities.update(("world/truth/keypoints", "world/truth/bones"))
            st = stats.get(i, {})
            if st.get("status", "HT_OK") != "HT_OK":
                rec.log("status", rr.TextLog("frame %d: %s" % (i, st["status"]), level="WARN"))
                entities.add("status")
            if progress:
                progress(n + 1, len(todo))

    # the time series: one column each
    for name in STAT_SERIES:
        have = [i for i in todo if isinstance(stats.get(i, {}).get(name), float)]
        if have:
            rec.send_columns("stats/" + name,
                             indexes=[rr.TimeColumn("frame", sequence=np.array(have))],
                             columns=rr.Scalars.columns(
                                 scalars=np.array([stats[i][name] for i in have])))
            entities.add("stats/" + name)
    if truth is not None:
        have = [i for i in todo if i < len(truth)]
        if have:
            err = np.linalg.norm(kps[np.array(have) - first] - truth[np.array(have)], axis=2)
            for name, vals in (("keypoint_mean_mm", err.mean(axis=1)),
                               ("keypoint_max_mm", err.max(axis=1))):
                rec.send_columns("error/" + name,
                                 indexes=[rr.TimeColumn("frame", sequence=np.array(have))],
                                 columns=rr.Scalars.columns(scalars=vals))
                entities.add("error/" + name)
    rec.flush()
    rec.disconnect()
    return {"frames": len(todo), "first": todo[0], "last": todo[-1],
            "entities": sorted(entities), "bytes": os.path.getsize(out_path),
            "seconds": time.perf_counter() - t0}


def build_parser():
    p = argparse.ArgumentParser(
        prog="python -m handtrack.record",
        description="Writes a Rerun recording (.rrd) of a tracking run: each frame's observed "
                    "points, the model's surface at the fitted pose, the fitted (and the ground "
                    "truth's) keypoints and bones in 3D, and the per-frame cost and errors as "
                    "time series, on the timeline \"frame\".",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("seq", metavar="SEQ", help="the sequence folder (camera.json, depth/)")
    p.add_argument("result", metavar="RESULT",
                   help="what `httrack track SEQ -o RESULT` wrote (poses.csv, keypoints.csv, "
                        "stats.csv, run.json)")
    p.add_argument("-o", "--output", required=True, metavar="RRD",
                   help="the recording to write (e.g. run.rrd); replaced if it is there")
    p.add_argument("--frames", type=_parse_frames, metavar="N|A:B",
                   help="record only the first N frames of the result, or frames A..B-1")
    p.add_argument("--segment", choices=("auto", "on", "off"), default="auto",
                   help="the observed points: on, the hand that ht_segment_hand() finds in "
                        "the whole frame; off, every pixel in the depth range; auto (default), "
                        "as the run did (run.json). A sequence's mask/NNNNNN.png wins over both, "
                        "as in `httrack track`")
    p.add_argument("--no-blueprint", action="store_true",
                   help="leave the viewer's layout to Rerun (default: a 3D view beside the "
                        "time series)")
    p.add_argument("-q", "--quiet", action="store_true", help="only the summary line")
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    if os.path.abspath(args.output).startswith(os.path.abspath(args.seq) + os.sep):
        print("record: the recording may not go inside SEQ %s" % args.seq, file=sys.stderr)
        return 2
    tty = not args.quiet and sys.stderr.isatty()

    def progress(k, n):
        if tty:
            print("\rrecord: frame %d of %d" % (k, n), end="", file=sys.stderr, flush=True)

    try:
        info = record(args.seq, args.result, args.output, frames=args.frames,
                      segment=args.segment, blueprint=not args.no_blueprint, progress=progress)
    except RecordError as e:
        if tty:
            print(file=sys.stderr)
        print("record: %s" % e, file=sys.stderr)
        return 1
    if tty:
        print(file=sys.stderr)
    print("record: %d frames (%d to %d), %d entities, %.1f MB in %.1f s: %s" % (
        info["frames"], info["first"], info["last"], len(info["entities"]),
        info["bytes"] / 1e6, info["seconds"], args.output))
    return 0


if __name__ == "__main__":
    sys.exit(main())
