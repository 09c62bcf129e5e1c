#!/usr/bin/env python3
"""Figure 4 of Ben-Henia & Bouakaz, and the success-rate curve, from results.

    python tools/plot_eval.py SEQ_DIR RESULT_DIR[=LABEL] ... -o fig4.png \
        [--success success.png]

SEQ_DIR is a sequence folder with the ground truth (poses.csv,
keypoints.csv); each RESULT_DIR is what `httrack track` wrote (poses.csv,
keypoints.csv), e.g. one per cost function. LABEL names its curves (default:
the folder's name).

fig4.png: top, the middle finger's PIP flexion (degrees) over the frames,
ground truth against each result; bottom, each result's absolute error.
--success: the fraction of frames whose largest keypoint error (over the 21
keypoints, mm) is under a threshold, for thresholds 0..--max-mm (80).

Reads the CSVs with numpy by their header names, so it needs neither the C
library nor the handtrack package; matplotlib draws with the Agg backend
(no display). Prints a summary line per result.
"""

import argparse
import os
import sys

import numpy as np

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_csv(path):
    """A poses.csv / keypoints.csv as (frame numbers, {column: values})."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    if not header or header[0] != "frame":
        raise SystemExit("%s: the header must start with 'frame', got %r" % (path, header[:1]))
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] and data.shape[1] != len(header):
        raise SystemExit("%s: %d columns in the header, %d in the rows"
                         % (path, len(header), data.shape[1]))
    cols = {name: data[:, i] for i, name in enumerate(header)}
    return data[:, 0].astype(np.int64) if data.shape[0] else np.zeros(0, np.int64), cols


def keypoint_array(cols):
    """(n, 21, 3) from the *_x, *_y, *_z columns, in header order."""
    names = [k[:-2] for k in cols if k.endswith("_x")]
    return np.stack([np.stack([cols[n + "_x"], cols[n + "_y"], cols[n + "_z"]], axis=-1)
                     for n in names], axis=1)


class Run:
    def __init__(self, folder, label=None):
        self.folder = folder
        self.label = label or os.path.basename(os.path.normpath(folder))
        path = os.path.join(folder, "poses.csv")
        if not os.path.exists(path):
            raise SystemExit("plot_eval.py: %s has no poses.csv (%s)" % (
                folder, "no such folder" if not os.path.isdir(folder) else "not a result or "
                "a sequence with ground truth"))
        self.pose_frames, self.poses = read_csv(path)
        kp_path = os.path.join(folder, "keypoints.csv")
        if os.path.exists(kp_path):
            self.kp_frames, kp_cols = read_csv(kp_path)
            self.keypoints = keypoint_array(kp_cols)
        else:
            self.kp_frames, self.keypoints = None, None


def common(frames_a, frames_b):
    """Indices into a and b of the frames both have."""
    _, ia, ib = np.intersect1d(frames_a, frames_b, return_indices=True)
    return ia, ib


def parse_result(arg):
    folder, _, label = arg.partition("=")
    return folder, (label or None)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__.split("\n\n", 1)[1])
    ap.add_argument("seq_dir", help="sequence folder with the ground truth")
    ap.add_argument("results", nargs="+", metavar="RESULT_DIR[=LABEL]")
    ap.add_argument("-o", "--output", required=True, help="Figure 4 PNG")
    ap.add_argument("--success", metavar="PNG", help="success-rate curve PNG")
    ap.add_argument("--param", default="middle_pip_flex",
                    help="pose parameter of Figure 4 (default middle_pip_flex)")
    ap.add_argument("--max-mm", type=float, default=80.0,
                    help="largest threshold of the success curve (default 80)")
    ap.add_argument("--dpi", type=int, default=120)
    args = ap.parse_args(argv)

    truth = Run(args.seq_dir, "ground truth")
    if args.param not in truth.poses:
        raise SystemExit("%s/poses.csv has no column %r" % (args.seq_dir, args.param))
    runs = [Run(*parse_result(r)) for r in args.results]

    fig, (ax_a, ax_e) = plt.subplots(2, 1, figsize=(8, 6), sharex=True,
                                     gridspec_kw={"height_ratios": [3, 2]})
    gt_deg = np.degrees(truth.poses[args.param])
    ax_a.plot(truth.pose_frames, gt_deg, color="black", linewidth=2.2, label="ground truth")
    summary = []
    for r in runs:
        if args.param not in r.poses:
            raise SystemExit("%s/poses.csv has no column %r" % (r.folder, args.param))
        it, ir = common(truth.pose_frames, r.pose_frames)
        frames = truth.pose_frames[it]
        deg = np.degrees(r.poses[args.param][ir])
        err = np.abs(deg - gt_deg[it])
        line, = ax_a.plot(frames, deg, linewidth=1.3, label=r.label)
        ax_e.plot(frames, err, linewidth=1.3, color=line.get_color(), label=r.label)
        r.angle_err = err
        summary.append(r)
    name = args.param.replace("_", " ")
    ax_a.set_ylabel("%s (deg)" % name)
    ax_a.set_title("%s: ground truth and tracked" % name)
    ax_a.legend(loc="best", fontsize=8)
    ax_a.grid(alpha=0.3)
    ax_e.set_xlabel("frame")
    ax_e.set_ylabel("|error| (deg)")
    ax_e.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(args.output, dpi=args.dpi)
    plt.close(fig)

    thresholds = np.linspace(0.0, args.max_mm, 161)
    if args.success:
        if truth.keypoints is None:
            raise SystemExit("%s has no keypoints.csv for --success" % args.seq_dir)
        fig, ax = plt.subplots(figsize=(6, 4.5))
    for r in runs:
        r.max_kp_err = None
        if r.keypoints is None or truth.keypoints is None:
            continue
        it, ir = common(truth.kp_frames, r.kp_frames)
        e = np.linalg.norm(r.keypoints[ir] - truth.keypoints[it], axis=2).max(axis=1)
        r.max_kp_err = e
        if args.success:
            rate = (e[None, :] < thresholds[:, None]).mean(axis=1)
            ax.plot(thresholds, rate, linewidth=1.5, label=r.label)
    if args.success:
        ax.set_xlabel("threshold on the largest keypoint error (mm)")
        ax.set_ylabel("fraction of frames under the threshold")
        ax.set_xlim(0, args.max_mm)
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
        ax.set_title("success rate")
        fig.tight_layout()
        fig.savefig(args.success, dpi=args.dpi)
        plt.close(fig)

    for r in summary:
        msg = "%s: %d frames, %s error mean %.2f deg, max %.2f deg" % (
            r.label, len(r.angle_err), args.param, r.angle_err.mean() if len(r.angle_err) else
            float("nan"), r.angle_err.max() if len(r.angle_err) else float("nan"))
        if r.max_kp_err is not None and len(r.max_kp_err):
            msg += "; largest keypoint error mean %.2f mm, frames under 20 mm %.0f%%" % (
                r.max_kp_err.mean(), 100.0 * (r.max_kp_err < 20.0).mean())
        print(msg)
    return 0


if __name__ == "__main__":
    sys.exit(main())
