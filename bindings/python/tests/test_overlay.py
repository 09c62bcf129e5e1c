"""httrack overlay: the pictures' size, the outline on the model's
silhouette edge, the signed depth difference's colour, the keypoints, and
frames it cannot draw skipped with a message."""

import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import handtrack as ht

MAGENTA = (255, 0, 255)
GREEN = (0, 220, 0)
NO_DATA = (255, 210, 0)  # yellow
GAP = 4


@pytest.fixture(scope="module")
def seq(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("overlay") / "seq"
    subprocess.run([cli, "synth", "-q", "-o", str(d), "--frames", "3"], check=True)
    return d


def results(folder, poses, shape=None):
    """A result folder as httrack track writes it, with the given poses."""
    folder.mkdir(parents=True, exist_ok=True)
    ht.write_results(folder, poses, np.stack([ht.keypoints(p) for p in poses]))
    return folder


def run(cli, *args, check=True):
    r = subprocess.run([cli, "overlay", *map(str, args)], capture_output=True, text=True)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def edge(mask):
    """Model pixels with a 4-neighbour off the model or off the image."""
    p = np.pad(mask, 1, constant_values=False)
    inner = p[:-2, 1:-1] & p[2:, 1:-1] & p[1:-1, :-2] & p[1:-1, 2:]
    return mask & ~inner


def near_segments(shape, pts, r):
    """Pixels within r of any bone between projected keypoints (pts, 21 x 2)."""
    yy, xx = np.mgrid[0:shape[0], 0:shape[1]]
    c = np.stack([xx + 0.5, yy + 0.5], -1).reshape(-1, 2)
    out = np.zeros(len(c), bool)
    for j in range(1, 21):
        a, b = pts[0 if (j - 1) % 4 == 0 else j - 1], pts[j]
        ab = b - a
        t = np.clip(((c - a) @ ab) / max(ab @ ab, 1e-9), 0, 1)
        out |= np.linalg.norm(c - (a + t[:, None] * ab), axis=1) < r
    return out.reshape(shape)


def project(camera, kp):
    """Keypoints (21 x 3 mm) to output pixel coordinates at zoom 1."""
    return np.stack([camera.fx * kp[:, 0] / kp[:, 2] + camera.cx + 0.5,
                     camera.fy * kp[:, 1] / kp[:, 2] + camera.cy + 0.5], 1)


def test_full_frame_outline_is_the_model_silhouette_edge(cli, seq, tmp_path):
    s = ht.Sequence(seq)
    pose = s.pose(1).as_array().copy()
    pose[2] += 10.0  # palm_tz: the model 10 mm behind the data
    res = results(tmp_path / "res", np.stack([s.pose(0).as_array(), pose, s.pose(2).as_array()]))
    out = tmp_path / "pic"
    r = run(cli, seq, res, "-o", out, "--full", "--zoom", "1", "--frames", "1")
    assert "overlay: 1 picture in" in r.stdout
    assert sorted(p.name for p in out.iterdir()) == ["000001.png"]
    img = np.asarray(Image.open(out / "000001.png").convert("RGB"))
    cam = s.camera
    assert img.shape == (cam.height, 2 * cam.width + GAP, 3)

    with ht.Tracker(cam, backend="c") as t:
        model = t.render_depth([ht.Pose(pose)])[0]
    e = edge(model > 0)
    assert e.sum() > 100
    # the bones and discs of both keypoint sets may cover the outline
    pts = [project(cam, ht.keypoints(ht.Pose(pose))),
           project(cam, np.asarray(s.keypoints[1]).reshape(21, 3))]
    covered = near_segments(model.shape, pts[0], 4.5) | near_segments(model.shape, pts[1], 4.5)
    for panel in (img[:, :cam.width], img[:, cam.width + GAP:]):
        magenta = np.all(panel == MAGENTA, axis=-1)
        assert not (magenta & ~e).any(), "outline pixels off the silhouette's edge"
        missing = e & ~magenta & ~covered
        assert not missing.any(), "%d edge pixels without outline" % missing.sum()
    assert np.all(img[:, cam.width:cam.width + GAP] == 32)

    # right panel: model minus data (about +10 mm, the data is noisy) as
    # RdBu: white (247, 247, 247) at 0, (178, 24, 43) at +25 mm and
    # beyond, (33, 102, 172) at -25 mm
    obs = s[1]
    inner = (model > 0) & ~e & ~covered & (obs > 0)
    dz = model.astype(float) - obs
    sel = inner
    assert sel.sum() > 150 and abs(np.median(dz[sel]) - 10) < 3
    f = np.clip(dz[sel] / 25.0, -1, 1)[:, None]
    end = np.where(f < 0, np.array([[33, 102, 172]]), np.array([[178, 24, 43]]))
    want = 247 + np.abs(f) * (end - 247)
    got = img[:, cam.width + GAP:][sel].astype(float)
    bad = np.abs(got - want).max(1) > 1.0
    assert not bad.any(), (np.argwhere(sel)[bad], got[bad], want[bad], dz[sel][bad])

    # the tracked keypoints: discs of radius 3 in green (the truth's
    # smaller cyan ones may lie over them), centred on their projections
    yy, xx = np.mgrid[0:cam.height, 0:cam.width]
    for x, y in pts[0][[0, 4, 8, 12, 16, 20]]:
        disc = (xx + 0.5 - x) ** 2 + (yy + 0.5 - y) ** 2 <= 9
        colours = {tuple(c) for c in img[:, :cam.width][disc]}
        assert colours <= {GREEN, (0, 255, 255)}, colours


def test_the_model_over_no_data_is_yellow(cli, seq, tmp_path):
    """reference.md: the right panel is yellow where the model covers no
    data: a hole cut in the frame under the model."""
    s = ht.Sequence(seq)
    holed = tmp_path / "seq"
    shutil.copytree(seq, holed)
    depth = s[1].copy()
    with ht.Tracker(s.camera, backend="c") as t:
        model = t.render_depth([s.pose(1)])[0]
    pts = [project(s.camera, ht.keypoints(s.pose(1))),
           project(s.camera, np.asarray(s.keypoints[1]).reshape(21, 3))]
    covered = near_segments(model.shape, pts[0], 4.5) | near_segments(model.shape, pts[1], 4.5)
    free = (model > 0) & ~edge(model > 0) & ~covered
    # the hole: the free model pixels nearest to the one farthest inside
    from scipy import ndimage
    inside = ndimage.distance_transform_edt(free)
    v, u = np.unravel_index(np.argmax(inside), inside.shape)
    yy, xx = np.mgrid[0:model.shape[0], 0:model.shape[1]]
    depth[free & ((yy - v) ** 2 + (xx - u) ** 2 <= 36)] = 0
    ht.write_depth_png(holed / "depth" / "000001.png", depth)
    res = results(tmp_path / "res", np.stack([s.pose(i).as_array() for i in range(3)]))
    run(cli, holed, res, "-o", tmp_path / "pic", "--full", "--zoom", "1", "--frames", "1")
    img = np.asarray(Image.open(tmp_path / "pic" / "000001.png").convert("RGB"))
    right = img[:, s.camera.width + GAP:]
    hole = free & (depth == 0)
    assert hole.sum() > 20, hole.sum()
    assert np.all(right[hole] == NO_DATA), {tuple(c) for c in right[hole]}
    # and only there: the model's pixels over data are not yellow
    over_data = free & (depth > 0)
    assert not np.any(np.all(right[over_data] == NO_DATA, axis=-1))


def test_crop_and_zoom_follow_the_model(cli, seq, tmp_path):
    s = ht.Sequence(seq)
    res = results(tmp_path / "res", np.stack([s.pose(i).as_array() for i in range(3)]))
    out = tmp_path / "pic"
    r = run(cli, seq, res, "-o", out)
    assert "overlay: 3 pictures in" in r.stdout
    with ht.Tracker(s.camera, backend="c") as t:
        models = t.render_depth([s.pose(i) for i in range(3)])
    for i, m in enumerate(models):
        ys, xs = np.nonzero(m)
        side = max(xs.max() - xs.min(), ys.max() - ys.min()) + 1
        margin = max(side // 4, 16)
        x0, x1 = max(xs.min() - margin, 0), min(xs.max() + margin, s.camera.width - 1)
        y0, y1 = max(ys.min() - margin, 0), min(ys.max() + margin, s.camera.height - 1)
        w, h = x1 - x0 + 1, y1 - y0 + 1
        zoom = min(max(-(-360 // h), 1), 8)
        img = Image.open(out / ("%06d.png" % i))
        assert img.size == (2 * w * zoom + GAP, h * zoom)
        assert img.mode == "RGB"
        assert "frame pixels %d..%d x %d..%d, zoom %d" % (x0, x1, y0, y1, zoom) in r.stdout


def test_a_missing_frame_is_skipped_with_a_message(cli, seq, tmp_path):
    part = tmp_path / "seq"
    shutil.copytree(seq, part)
    (part / "depth" / "000001.png").unlink()
    s = ht.Sequence(seq)
    res = results(tmp_path / "res", np.stack([s.pose(i).as_array() for i in range(3)]))
    out = tmp_path / "pic"
    r = run(cli, part, res, "-o", out, "--frames", "0:3")
    assert "frame 1 skipped" in r.stderr and "000001.png" in r.stderr
    assert "overlay: 2 pictures in %s, 1 frame skipped" % out in r.stdout
    assert sorted(p.name for p in out.iterdir()) == ["000000.png", "000002.png"]
    out2 = tmp_path / "pic2"
    r = run(cli, seq, res, "-o", out2, "--frames", "2,0")
    assert "overlay: 2 pictures in %s\n" % out2 in r.stdout
    assert sorted(p.name for p in out2.iterdir()) == ["000000.png", "000002.png"]


def test_frames_the_result_lacks_and_bad_options(cli, seq, tmp_path):
    s = ht.Sequence(seq)
    res = results(tmp_path / "res", np.stack([s.pose(0).as_array(), s.pose(1).as_array()]))
    out = tmp_path / "pic"
    r = run(cli, seq, res, "-o", out, "--frames", "1:", check=False)
    assert r.returncode == 0
    assert "frames 2 to 2 skipped: the result has no poses for them" in r.stderr
    r = run(cli, seq, res, "-o", out, "--frames", "5:9", check=False)
    assert r.returncode == 1 and "has 2 poses (frames 0 to 1): none for frame 5" in r.stderr
    for bad in (["--zoom", "0"], ["--zoom", "x"], ["--frames", "3:2"], ["--frames", "-1"],
                ["--frames", "0,"], ["--frames", "0,x"], ["--frames", ""],
                ["--diff-range", "0"], ["--camera", "nope"], ["--depth-scale", "-1"]):
        r = run(cli, seq, res, "-o", out, *bad, check=False)
        assert r.returncode == 2, bad
        assert "httrack overlay:" in r.stderr
    r = run(cli, seq, res, check=False)
    assert r.returncode == 2 and "-o DIR" in r.stderr
    r = run(cli, seq, tmp_path / "nowhere", "-o", out, check=False)
    assert r.returncode == 1 and "poses.csv" in r.stderr
