#!/usr/bin/env python3
"""Real depth frames: hadjust_user1 (ICCV 2017, EPFL) tracked and measured.

The frames stay in ../shared/data/real (their licence does not let them into
the repository); this script turns them into a sequence folder under the
build tree, tracks it with `httrack track` and measures how well the model
explains the data both ways. Subcommands:

  prepare   SRC OUT   hadjust_user1 -> a sequence folder OUT: camera.json
                      (fx = fy = 287.26; the dataset's MATLAB back-projection
                      uses 1-based pixels about (160, 120), that is (159, 119)
                      0-based), depth/00000K.png for K = 1..8 (frame k is
                      000(k-1)) with the dataset's own mask.png applied, as its
                      MATLAB code does (D(M == 0) = 0): hand segmentation in a
                      whole scene is a separate issue.
  start     SEQ OUT   the documented manual start of frame 0 (poses.csv, one
                      row): the palm frame from the hand cloud's principal
                      axes (fingers along the longest one, towards the top of
                      the image; palm normal the shortest, towards the
                      camera), the palm centre at the cloud's centroid and
                      10 mm behind it, the fingers straight and spread as the
                      user spreads them in frame 1 (index +0.15, ring -0.15,
                      little -0.35 rad of abduction, thumb CMC abduction
                      0.3).
  coverage  SEQ RUN   per frame, the share of observed hand points within 5 mm
                      (--mm) of the model's surface and of the model's points
                      within 5 mm of the data: the model rendered at the
                      run's pose (RUN/shape.json if there is one, else
                      --shape, else the default hand) at the camera's
                      resolution, its points and the observed ones
                      back-projected, nearest neighbours by scipy's cKDTree.
  peer      SRC SHAPE the fitted shape beside the hmodel sphere-mesh that the
                      published tracker (htrack, calibrated to this user)
                      fitted: finger lengths (sphere centre to centre), radii
                      at each joint, the knuckle span (index to little MCP);
                      --doc FILE: into FILE (docs/benchmarks.md) between
                      its "<!-- peer-table -->" markers.
  segment   SRC OUT   ht_segment_hand() on every raw frame, no mask and no pose
                      given: for hadjust_user1 (SRC) the IoU with the dataset's
                      own mask.png; for sr305_ondris (--sr305 DIR) the point
                      counts and depth ranges, and a picture of all 19 frames
                      with the segmented hand in red (OUT, a PNG; the frames
                      are MIT-licensed); --doc FILE: the tables into FILE
                      (docs/benchmarks.md) between its "<!-- segment-table -->"
                      markers.
  init      SRC OUT   no pose given: each hadjust_user1 frame (raw depth, no mask)
                      initialised on its own (ht_initialize()), the share of
                      the segmented hand within 10 mm of the model and of the
                      model within 10 mm of the data, and the time (after one
                      untimed call, which opens the tracker's OpenCL device); the same
                      8 raw frames tracked in order by `httrack track`; then the
                      two sr305_ondris sequences (--sr305 DIR) turned into
                      sequence folders under OUT and tracked with `httrack
                      track` and no pose given, and drawn by `httrack overlay`
                      (--picture PNG: the best two and worst two frames by
                      coverage in one picture); and, per hadjust_user1 frame,
                      how far both runs' keypoints are from the matching sphere
                      centres of the hmodel fit (HMODEL_KEYPOINTS: by name, the
                      wrist at the midpoint of the two wrist spheres that join
                      the palm), placed in the camera by one translation fitted
                      to the 8 frames' masked data, and how much of that data
                      hmodel's own mesh explains; --doc FILE: the tables into
                      FILE (docs/benchmarks.md) between its "<!-- init-table -->"
                      and "<!-- peer-keypoint-table -->" markers.
  init-ab   SRC LIB   the initialisation's time per hadjust_user1 frame (as init
                      measures it) with this build's library and with LIB (a
                      baseline libhandtrack.so, e.g. another checkout's build),
                      in alternating processes, --rounds times each (default
                      3): per frame the median and range of each, the ratio
                      of the medians and the share of the segmented hand
                      within 10 mm of the model with each; --doc FILE: into
                      FILE between its "<!-- init-ab-table -->" markers.
  init-times SRC -    one process of init-ab: the 8 frames' times and
                      coverage, one line each.
  run       SRC OUT   prepare, start, track frames 1..N (--frames, default 4) in
                      order with --cost (default fd) and --calibrate N, and
                      print the coverage table (--doc FILE: into FILE,
                      docs/benchmarks.md, between its "<!-- real-table -->"
                      markers). --readme FILE is --doc's old name.

usage: real_frames.py SUBCOMMAND ARGS [--httrack PATH] [...]
Needs numpy, scipy and pillow (build/venv has them).
"""
import argparse
import json
import os
import sys

import numpy as np

from tool_common import ROOT, default_httrack, run_checked, add_doc_option, write_between

sys.path.insert(0, os.path.join(ROOT, "bindings", "python"))
import handtrack as ht  # noqa: E402

HADJUST_CAMERA = ht.Camera(320, 240, 287.26, 287.26, 159.0, 119.0)
FINGERS = ("thumb", "index", "middle", "ring", "little")


def read_png(path):
    from PIL import Image

    return np.array(Image.open(path))


def prepare(src, out):
    os.makedirs(os.path.join(out, "depth"), exist_ok=True)
    HADJUST_CAMERA.write_json(os.path.join(out, "camera.json"))
    n = 0
    for k in range(1, 9):
        d = read_png(os.path.join(src, str(k), "depth.png")).astype(np.uint16)
        m = read_png(os.path.join(src, str(k), "mask.png")) > 0
        d = np.where(m, d, 0).astype(np.uint16)
        ht.write_depth_png(os.path.join(out, "depth", "%06d.png" % (k - 1)), d)
        n += 1
    return n


def manual_start(depth, camera):
    """See the module's docstring (start)."""
    from scipy.spatial.transform import Rotation

    a = camera.depth_to_points(depth, 100.0, 2000.0).astype(np.float64)
    c = a.mean(axis=0)
    _, _, vt = np.linalg.svd(a - c, full_matrices=False)
    along, normal = vt[0], vt[2]
    if along[1] > 0:   # fingers up the image: -y
        along = -along
    if normal[2] > 0:  # the palm faces the camera: its normal towards -z
        normal = -normal
    ey, ez = -along, -normal  # palm frame: fingers -y, back of the hand +z
    ex = np.cross(ey, ez)
    p = ht.Pose()
    p.palm_tx, p.palm_ty, p.palm_tz = c[0], c[1], c[2] + 10.0
    p.palm_rx, p.palm_ry, p.palm_rz = Rotation.from_matrix(np.stack([ex, ey, ez], 1)).as_rotvec()
    p.index_mcp_abd, p.ring_mcp_abd, p.little_mcp_abd, p.thumb_cmc_abd = 0.15, -0.15, -0.35, 0.3
    return p


def coverage(seq_dir, run_dir, mm=5.0, shape_path=None):
    seq = ht.Sequence(seq_dir)
    if os.path.exists(os.path.join(run_dir, "shape.json")):
        shape = ht.HandShape.read_json(os.path.join(run_dir, "shape.json"))
    elif shape_path:
        shape = ht.HandShape.read_json(shape_path)
    else:
        shape = ht.HandShape()
    poses = ht.read_poses_csv(os.path.join(run_dir, "poses.csv"))
    rows = []
    with ht.Tracker(seq.camera, shape=shape, backend="c") as t:
        for i, p in enumerate(poses):
            obs = seq[i]
            a = seq.camera.depth_to_points(obs, 100.0, 2000.0).astype(np.float64)
            if len(a) == 0:
                rows.append((i, 0.0, 0.0, 0, 0))
                continue
            da, db, nb = model_coverage(t, seq.camera, a, a, ht.Pose(p), mm)
            rows.append((i, da, db, len(a), nb))
    return rows


def hmodel(src, k):
    """Frame k's sphere centres (38 x 3) and radii (38) of the hmodel fit."""
    def nums(name):
        txt = open(os.path.join(src, str(k), name)).read().replace("\x12", " ")
        v = np.array(txt.split(), dtype=np.float64)
        return v[1:1 + int(v[0]) * (3 if name == "C.txt" else 1)]
    return nums("C.txt").reshape(-1, 3), nums("R.txt")


# hmodel's finger chains, as its B.txt lists them (sphere indices, tip to
# base): the little finger's chain has the leftmost centres in frame 1 (a
# right hand, palm to the camera, y up), the thumb's the rightmost and the
# largest base radius.
HMODEL_CHAINS = {"little": (0, 1, 2, 3), "ring": (4, 5, 6, 7), "middle": (8, 9, 10, 11),
                 "index": (12, 13, 14, 15), "thumb": (16, 17, 18, 19)}


# Our 21 keypoints (ht.KEYPOINT_NAMES' order) as hmodel sphere indices, by
# name: each finger's chain base to tip (for the thumb: base, bottom,
# middle, top against our CMC, MCP, IP, tip); our wrist, the palm's base,
# against the midpoint of hmodel's two wrist spheres that join the palm (34
# and 35; the wrist's other two, 36 and 37, lie some 40 mm down the forearm:
# B.txt's last blocks are (36, 35, 34) and (37, 36, 35)).
HMODEL_KEYPOINTS = [(34, 35)] + [(HMODEL_CHAINS[name][3 - j],) for name in FINGERS
                                 for j in range(4)]


def blocks_of(src, k):
    """Frame k's hmodel blocks (B.txt): index triples, 32767 = a pair."""
    v = np.array(open(os.path.join(src, str(k), "B.txt")).read().split(), dtype=np.int64)
    return v[1:1 + int(v[0]) * 3].reshape(-1, 3)


def hmodel_surface(c, r, blocks, n=24):
    """hmodel's sphere-mesh as dense spheres: each block (a pair: a capsule of
    linearly varying radius; a triple: a wedge) sampled by interpolating its
    centres and radii; the distance to it is min(|p - c| - r)."""
    cs, rs = [], []
    for b in blocks:
        if b[2] == 32767:
            w = np.linspace(0, 1, n)[:, None]
            cs.append((1 - w) * c[b[0]] + w * c[b[1]])
            rs.append(((1 - w) * r[b[0]] + w * r[b[1]]).ravel())
        else:
            g = np.linspace(0, 1, n // 2)
            w = np.array([(1 - u - v, u, v) for u in g for v in g if u + v <= 1])
            cs.append(w @ c[b])
            rs.append(w @ r[b])
    return np.concatenate(cs), np.concatenate(rs)


def surface_distance(points, cs, rs, chunk=4096):
    out = np.empty(len(points))
    for i in range(0, len(points), chunk):
        p = points[i:i + chunk]
        out[i:i + chunk] = (np.linalg.norm(p[:, None, :] - cs[None], axis=2) - rs).min(1)
    return out


def hmodel_placement(src):
    """hmodel's centres are in htrack's world frame, a fixed translation from
    the camera's (y up): the translation (mm) that puts the 8 frames'
    sphere-meshes on their masked data, fitted once (Nelder-Mead on the mean
    |distance| of every 8th masked point to the surface), and each frame's
    masked points (camera, y up) with their distances to the placed mesh."""
    from scipy.optimize import minimize

    frames = []
    for k in range(1, 9):
        c, r = hmodel(src, k)
        d = read_png(os.path.join(src, str(k), "depth.png")).astype(np.uint16)
        m = read_png(os.path.join(src, str(k), "mask.png"))
        pts = HADJUST_CAMERA.depth_to_points(np.where(m > 0, d, 0).astype(np.uint16))
        pts = pts.astype(np.float64) * [1.0, -1.0, 1.0]  # htrack's y up
        frames.append((pts,) + hmodel_surface(c, r, blocks_of(src, k)))

    def mean_abs(t):
        return np.mean([np.mean(np.abs(surface_distance(p[::8], cs + t, rs)))
                        for p, cs, rs in frames])
    x0 = np.array([0.0, 0.0, 400.0])
    res = minimize(mean_abs, x0, method="Nelder-Mead",
                   options=dict(xatol=0.05, fatol=1e-4,
                                initial_simplex=[x0] + [x0 + 20 * e for e in np.eye(3)]))
    return res.x, [surface_distance(p, cs + res.x, rs) for p, cs, rs in frames]


def peer_keypoint_table(src, runs, mm=10.0):
    """Per frame, how far our keypoints are from hmodel's matching sphere
    centres (HMODEL_KEYPOINTS), for each run in runs ((label, 8 poses));
    and how much of the masked data hmodel's own mesh explains."""
    offset, dist = hmodel_placement(src)
    flip = np.array([1.0, -1.0, 1.0])  # htrack's y up -> our y down
    peer = []
    for k in range(1, 9):
        c = (hmodel(src, k)[0] + offset) * flip
        peer.append(np.array([c[list(ix)].mean(0) for ix in HMODEL_KEYPOINTS]))
    tips = [4, 8, 12, 16, 20]
    lines = ["| hadjust_user1 frame | hmodel: masked data within %g mm of its mesh |" % mm
             + "".join(" %s: keypoints from hmodel's, mean (mm) | wrist, MCPs, tips (mm) | "
                       "fingertips nearest hmodel's own |" % label for label, _ in runs),
             "|---|---|" + "---|---|---|" * len(runs)]
    for k in range(1, 9):
        row = "| %d | %.0f%% |" % (k, 100 * np.mean(np.abs(dist[k - 1]) <= mm))
        for _, poses in runs:
            kp = ht.keypoints(ht.Pose(poses[k - 1]))
            e = np.linalg.norm(kp - peer[k - 1], axis=1)
            mcps = [1] + [5, 9, 13, 17]
            own = sum(int(np.argmin(np.linalg.norm(peer[k - 1][tips] - kp[tp], axis=1)) == i)
                      for i, tp in enumerate(tips))
            row += " %.1f | %.0f, %.0f, %.0f | %d of 5 |" % (
                e.mean(), e[0], e[mcps].mean(), e[tips].mean(), own)
        lines.append(row)
    return lines, offset


def peer_table(src, shape):
    c, r = hmodel(src, 1)
    same = all(np.allclose(hmodel(src, k)[1], r) for k in range(2, 9))
    s = shape.scale
    lines = ["| | handtrack (fitted) | hmodel (htrack's calibration) |", "|---|---|---|"]
    span_ours = s * np.linalg.norm(shape.finger_base_mm[1] - shape.finger_base_mm[4])
    span_peer = np.linalg.norm(c[15] - c[3])
    lines.append("| knuckle span, index to little MCP (mm) | %.1f | %.1f |" % (span_ours, span_peer))
    lines.append("| palm width (ours: the ellipsoid's; peer: span + the two MCP radii) (mm) "
                 "| %.1f | %.1f |" % (s * shape.palm_width_mm, span_peer + r[15] + r[3]))
    for f, name in enumerate(FINGERS):
        ch = HMODEL_CHAINS[name]
        peer_len = sum(np.linalg.norm(c[ch[i]] - c[ch[i + 1]]) for i in range(3))
        ours_len = s * shape.finger_length_mm[f].sum()
        lines.append("| %s length, base joint to tip centre (mm) | %.1f | %.1f |"
                     % (name, ours_len, peer_len))
        peer_r = "/".join("%.1f" % r[ch[3 - i]] for i in range(4))
        ours_r = "/".join("%.1f" % (s * v) for v in shape.finger_radius_mm[f])
        lines.append("| %s radii, base to tip (mm) | %s | %s |" % (name, ours_r, peer_r))
    note = ("hmodel's radii are the same in all 8 frames" if same else
            "hmodel's radii differ between frames; frame 1's are shown")
    return "\n".join(lines), note


def segmentation(src, sr305, picture):
    """The segment subcommand; returns docs/benchmarks.md's tables."""
    lines = ["| hadjust_user1 frame | hand pixels (ours) | mask.png pixels | IoU |",
             "|---|---|---|---|"]
    ious = []
    for k in range(1, 9):
        d = read_png(os.path.join(src, str(k), "depth.png")).astype(np.uint16)
        m = read_png(os.path.join(src, str(k), "mask.png")) > 0
        hand, info = ht.segment_hand(HADJUST_CAMERA, d)
        ours = hand > 0
        iou = np.count_nonzero(ours & m) / np.count_nonzero(ours | m)
        ious.append(iou)
        lines.append("| %d | %d | %d | %.3f |" % (k, info["pixels"], np.count_nonzero(m), iou))
    lines += ["", "Lowest IoU %.3f." % min(ious)]
    if sr305:
        import glob

        cam, fmt = ht.camera_preset("sr305")
        files = sorted(glob.glob(os.path.join(sr305, "*", "*.png")),
                       key=lambda p: (os.path.basename(os.path.dirname(p)),
                                      int(os.path.basename(p)[:-4])))
        lines += ["", "| sr305_ondris frame | hand points | depth of the hand (mm) | wrist, "
                  "from the tip (mm) |", "|---|---|---|---|"]
        shown = []
        for p in files:
            d = ht.read_depth(p, cam, fmt)
            hand, info = ht.segment_hand(cam, d, depth_min_mm=fmt.min_mm, depth_max_mm=fmt.max_mm)
            z = hand[hand > 0]
            name = "%s/%s" % (os.path.basename(os.path.dirname(p)), os.path.basename(p))
            lines.append("| %s | %d | %d..%d | %.0f |" % (name, info["pixels"], z.min(), z.max(),
                                                          info["wrist_mm"]))
            shown.append((name, d, hand))
        if picture:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            fig, axes = plt.subplots(4, 5, figsize=(15, 9))
            for a in axes.ravel():
                a.axis("off")
            for a, (name, d, hand) in zip(axes.ravel(), shown):
                g = np.where(d > 0, np.clip((d.astype(float) - 300) / 1200, 0, 1), 1.0)
                rgb = np.stack([g, g, g], -1)
                rgb[hand > 0] = (0.95, 0.2, 0.2)
                a.imshow(rgb)
                a.set_title(name, fontsize=8)
            fig.suptitle("ht_segment_hand() on raw SR305 frames (no mask, no pose): the hand "
                         "in red. Depth: L. Ondris, hand-recognition (MIT)", fontsize=10)
            plt.tight_layout()
            plt.savefig(picture, dpi=50)
    return "\n".join(lines)


def model_coverage(t, cam, data_points, hand_points, pose, mm):
    from scipy.spatial import cKDTree

    b = cam.depth_to_points(t.render_depth(pose)[0]).astype(np.float64)
    if len(b) == 0:
        return 0.0, 0.0, 0
    return (float(np.mean(cKDTree(b).query(hand_points)[0] <= mm)),
            float(np.mean(cKDTree(data_points).query(b)[0] <= mm)), len(b))


def init_alone(src, mm=10.0):
    """Each of the 8 hadjust_user1 frames initialised alone, after one
    untimed call (the tracker builds its OpenCL programs and opens its
    renderer on first use, which frame 1's time would carry): rows of
    (frame, pose, seconds, hand covered, model covered, model pixels)."""
    rows = []
    with ht.Tracker(HADJUST_CAMERA) as t:
        t.initialize(read_png(os.path.join(src, "1", "depth.png")).astype(np.uint16))
        for k in range(1, 9):
            d = read_png(os.path.join(src, str(k), "depth.png")).astype(np.uint16)
            pose, st = t.initialize(d)
            hand, _ = ht.segment_hand(HADJUST_CAMERA, d)
            h = HADJUST_CAMERA.depth_to_points(hand).astype(np.float64)
            da, db, nb = model_coverage(t, HADJUST_CAMERA, h, h, pose, mm)
            rows.append((k, np.array(pose), st["time_s"], da, db, nb))
    return rows


def init_ab(src, baseline_lib, rounds):
    """The init-ab subcommand's table: this build against baseline_lib, in
    alternating processes."""
    import statistics
    import subprocess

    libs = {"now": os.environ["HANDTRACK_LIBRARY"], "baseline": os.path.abspath(baseline_lib)}
    runs = {"now": [], "baseline": []}
    for _ in range(rounds):
        for name in ("baseline", "now"):
            env = dict(os.environ, HANDTRACK_LIBRARY=libs[name])
            out = subprocess.run([sys.executable, os.path.abspath(__file__), "init-times", src,
                                  "-"], env=env, check=True, capture_output=True, text=True)
            runs[name].append([tuple(float(x) for x in line.split())
                               for line in out.stdout.splitlines() if line.strip()])
    lines = ["| hadjust_user1 frame | baseline: time (s), median (range) | now: time (s), median "
             "(range) | now / baseline | hand within 10 mm, baseline / now |",
             "|---|---|---|---|---|"]
    for k in range(8):
        med = {}
        cells = []
        for name in ("baseline", "now"):
            ts = [r[k][1] for r in runs[name]]
            med[name] = statistics.median(ts)
            cells.append("%.2f (%.2f-%.2f)" % (med[name], min(ts), max(ts)))
        lines.append("| %d | %s | %s | %.2f | %.0f%% / %.0f%% |" % (
            k + 1, cells[0], cells[1], med["now"] / med["baseline"],
            100 * runs["baseline"][0][k][2], 100 * runs["now"][0][k][2]))
    lines += ["", "%d alternating runs of each; baseline %s." % (rounds, baseline_lib)]
    return "\n".join(lines)


def initialisation(src, sr305, out, httrack, mm=10.0, picture=None):
    """The init subcommand; returns docs/benchmarks.md's tables."""
    import glob

    lines = ["| hadjust_user1 frame, alone | segmented hand within %g mm of the model | model "
             "within %g mm of the data | model pixels | time (s) |" % (mm, mm),
             "|---|---|---|---|---|"]
    alone = []
    for k, pose, dt, da, db, nb in init_alone(src, mm):
        alone.append(pose)
        lines.append("| %d | %.0f%% | %.0f%% | %d | %.1f |" % (k, 100 * da, 100 * db, nb, dt))
    # the same frames, raw and in order, tracked with no pose given
    raw = os.path.join(out, "hadjust_user1-raw")
    os.makedirs(os.path.join(raw, "depth"), exist_ok=True)
    HADJUST_CAMERA.write_json(os.path.join(raw, "camera.json"))
    for k in range(1, 9):
        dst = os.path.join(raw, "depth", "%06d.png" % (k - 1))
        if not os.path.exists(dst):
            os.symlink(os.path.abspath(os.path.join(src, str(k), "depth.png")), dst)
    res = raw + "-run"
    run_checked([httrack, "track", "-q", "--force", raw, "-o", res])
    poses = ht.read_poses_csv(os.path.join(res, "poses.csv"))
    stats = open(os.path.join(res, "stats.csv")).read().splitlines()[1:]
    lines += ["", "| hadjust_user1, raw, tracked in order with no pose given | segmented hand "
              "within %g mm of the model | model within %g mm of the data | re-initialised |"
              % (mm, mm), "|---|---|---|---|"]
    seq = ht.Sequence(raw)
    with ht.Tracker(HADJUST_CAMERA) as t:
        for i, p in enumerate(poses):
            hand, _ = ht.segment_hand(HADJUST_CAMERA, seq[i])
            h = HADJUST_CAMERA.depth_to_points(hand).astype(np.float64)
            da, db, _ = model_coverage(t, HADJUST_CAMERA, h, h, ht.Pose(p), mm)
            lines.append("| %d | %.0f%% | %.0f%% | %s |" % (
                i + 1, 100 * da, 100 * db, "yes" if stats[i].split(",")[-1] == "1" else "no"))
    peer_lines, offset = peer_keypoint_table(src, [("each frame alone", alone),
                                                   ("tracked in order", poses)], mm)
    peer_text = "\n".join(peer_lines) + (
        "\n\nhmodel's centres placed by the translation (%.1f, %.1f, %.1f) mm from htrack's "
        "world to the camera (y up), fitted once to the 8 frames' masked data." % tuple(offset))
    if not sr305:
        return "\n".join(lines), peer_text
    cam, fmt = ht.camera_preset("sr305")
    lines += ["", "| sr305_ondris, tracked with no pose given | frame | model within %g mm of "
              "the data | segmented hand within %g mm of the model | model pixels |" % (mm, mm),
              "|---|---|---|---|---|"]
    scored = []  # (lesser coverage, overlay PNG, caption) per SR305 frame
    for folder in sorted(glob.glob(os.path.join(sr305, "2021*"))):
        name = os.path.basename(folder)
        seq_dir = os.path.join(out, name)
        os.makedirs(os.path.join(seq_dir, "depth"), exist_ok=True)
        frames = sorted(glob.glob(os.path.join(folder, "*.png")),
                        key=lambda p: int(os.path.basename(p)[:-4]))
        for i, p in enumerate(frames):
            dst = os.path.join(seq_dir, "depth", "%06d.png" % i)
            if not os.path.exists(dst):
                os.symlink(os.path.abspath(p), dst)
        res = os.path.join(out, name + "-run")
        run_checked([httrack, "track", "-q", "--force", seq_dir, "-o", res, "--camera", "sr305"])
        run_checked([httrack, "overlay", "-q", seq_dir, res, "-o", res + "/overlay",
                     "--camera", "sr305"])
        seq = ht.Sequence(seq_dir, camera="sr305")
        poses = ht.read_poses_csv(os.path.join(res, "poses.csv"))
        with ht.Tracker(cam) as t:
            for i, p in enumerate(poses):
                d = seq[i]
                hand, _ = ht.segment_hand(cam, d, depth_min_mm=fmt.min_mm, depth_max_mm=fmt.max_mm)
                a = cam.depth_to_points(d, fmt.min_mm, fmt.max_mm).astype(np.float64)
                h = cam.depth_to_points(hand).astype(np.float64)
                da, db, nb = model_coverage(t, cam, a, h, ht.Pose(p), mm)
                lines.append("| %s | %s | %.0f%% | %.0f%% | %d |" % (
                    name, os.path.basename(frames[i]), 100 * db, 100 * da, nb))
                scored.append((min(da, db), os.path.join(res, "overlay", "%06d.png" % i),
                               "%s/%s" % (name, os.path.basename(frames[i])),
                               "model within 10 mm of the data %.0f%%, hand within 10 mm of "
                               "the model %.0f%%" % (100 * db, 100 * da)))
    if picture:
        overlay_montage(scored, picture)
    return "\n".join(lines), peer_text


def overlay_montage(scored, picture):
    """The two frames the model covers best both ways and the two it covers
    worst (their `httrack overlay` pictures), in one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    scored = sorted(scored)
    pick = scored[-2:][::-1] + scored[:2]
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.4), layout="constrained")
    for a, (_, png, name, cover), kind in zip(axes.ravel(), pick,
                                              ("best", "second best", "worst", "second worst")):
        a.imshow(np.asarray(Image.open(png)))
        a.set_title("%s, the %s of 19\n%s" % (name, kind, cover), fontsize=9)
        a.axis("off")
    fig.suptitle("httrack track --camera sr305 with no pose given, drawn by httrack overlay: left "
                 "the depth, right the model's depth minus the data (blue in front, red behind, "
                 "+-25 mm; yellow: model over no data).\nDepth frames: L. Ondris, "
                 "hand-recognition (MIT licence)", fontsize=9)
    plt.savefig(picture, dpi=80)


def coverage_lines(rows, mm):
    out = ["| frame | observed points | model points | observed within %g mm of the model "
           "| model within %g mm of the data |" % (mm, mm), "|---|---|---|---|---|"]
    for i, da, db, na, nb in rows:
        out.append("| %d | %d | %d | %.0f%% | %.0f%% |" % (i + 1, na, nb, 100 * da, 100 * db))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("command", choices=["prepare", "start", "coverage", "peer", "segment", "init",
                                        "init-ab", "init-times", "run"])
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--httrack", default=os.environ.get("HTTRACK", default_httrack()))
    ap.add_argument("--mm", type=float, default=5.0)
    ap.add_argument("--shape")
    ap.add_argument("--frames", type=int, default=4)
    ap.add_argument("--cost", default="fd")
    ap.add_argument("--calibrate", type=int, default=0)
    ap.add_argument("--track-args", default="", help="more `httrack track` options")
    add_doc_option(ap)
    ap.add_argument("--sr305", help="the sr305_ondris folder (segment, init)")
    ap.add_argument("--picture", help="init: the SR305 overlay montage PNG to write")
    ap.add_argument("--rounds", type=int, default=3, help="init-ab: runs of each library")
    a = ap.parse_args()
    if a.command == "prepare":
        print("%d frames in %s" % (prepare(a.a, a.b), a.b))
    elif a.command == "start":
        seq = ht.Sequence(a.a)
        ht.write_poses_csv(a.b, [manual_start(seq[0], seq.camera)])
        print(a.b)
    elif a.command == "coverage":
        print("\n".join(coverage_lines(coverage(a.a, a.b, a.mm, a.shape), a.mm)))
    elif a.command == "init":
        text, peer_text = initialisation(a.a, a.sr305, a.b, a.httrack, picture=a.picture)
        print(text + "\n\n" + peer_text)
        if a.doc:
            write_between(a.doc, "init-table", text)
            write_between(a.doc, "peer-keypoint-table", peer_text)
    elif a.command == "init-times":
        for k, _, dt, da, db, _ in init_alone(a.a):
            print("%d %.4f %.4f %.4f" % (k, dt, da, db), flush=True)
    elif a.command == "init-ab":
        if a.rounds < 1:
            ap.error("--rounds must be at least 1")
        if not os.path.isfile(a.b):
            ap.error("init-ab: %s is not a file (the baseline libhandtrack.so)" % a.b)
        text = init_ab(a.a, a.b, a.rounds)
        print(text)
        if a.doc:
            write_between(a.doc, "init-ab-table", text)
    elif a.command == "segment":
        text = segmentation(a.a, a.sr305, a.b)
        print(text)
        if a.doc:
            write_between(a.doc, "segment-table", text)
    elif a.command == "peer":
        table, note = peer_table(a.a, ht.HandShape.read_json(a.b))
        print(table + "\n\n" + note)
        if a.doc:
            write_between(a.doc, "peer-table", table + "\n\n" + note + ".")
    else:
        out = a.b
        seq = os.path.join(out, "seq")
        prepare(a.a, seq)
        start = os.path.join(out, "start.csv")
        ht.write_poses_csv(start, [manual_start(ht.Sequence(seq)[0], HADJUST_CAMERA)])
        res = os.path.join(out, "run-%s%s" % (a.cost, "-cal%d" % a.calibrate if a.calibrate else ""))
        cmd = [a.httrack, "track", "-q", "--force", seq, "-o", res, "--init", start, "--frames",
               str(a.frames), "--cost", a.cost, "--segment-margin", "0"] + a.track_args.split()
        if a.calibrate:
            cmd += ["--calibrate", str(a.calibrate)]
        if a.shape:
            cmd += ["--shape", a.shape]
        print(run_checked(cmd).strip())
        rows = coverage(seq, res, a.mm, a.shape)
        lines = coverage_lines(rows, a.mm)
        text = "\n".join(lines)
        print(text)
        with open(res + ".coverage.md", "w") as f:
            f.write(text + "\n")
        if a.doc:
            write_between(a.doc, "real-table", text)


if __name__ == "__main__":
    main()
