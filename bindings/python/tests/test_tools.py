"""The tool commands of docs/benchmarks.md run as printed: a script under
tools/ that imports handtrack finds the build tree's library without
HANDTRACK_LIBRARY (tools/tool_common.py), init_experiment.py's table has its
rows, and the scripts write their tables where the docs keep them: between
the markers of docs/benchmarks.md (--doc FILE, or --readme FILE, its old
name), none of which is left in the README."""

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO

BUILD_LIB = REPO / "build" / "src" / "libhandtrack.so"
TOOLS = REPO / "tools"
BENCHMARKS = REPO / "docs" / "benchmarks.md"


def table_names():
    """The marker names the scripts write, read from their source."""
    names = set()
    for p in TOOLS.glob("*.py"):
        names |= set(re.findall(r'write_between\(a\.doc, "([a-z-]+)"', p.read_text()))
    names |= set(re.findall(r'write_between\(sys\.argv\[2\], "([a-z-]+)"',
                            (TOOLS / "paper_experiment.sh").read_text()))
    return names


def test_every_table_a_script_writes_has_its_markers_in_benchmarks_md():
    names = table_names()
    assert {"paper-table", "shape-table", "real-table", "peer-table", "segment-table",
            "init-table", "init-synth-table", "evals-table", "outputs-table"} <= names, names
    doc, readme = BENCHMARKS.read_text(), (REPO / "README.md").read_text()
    for n in names:
        m0, m1 = "<!-- %s -->" % n, "<!-- /%s -->" % n
        assert doc.count(m0) == 1 and doc.count(m1) == 1, n
        assert doc.index(m0) < doc.index(m1), n
        assert m0 not in readme and m1 not in readme, n


def run_py(code):
    return subprocess.run([sys.executable, "-c", code], cwd=TOOLS, capture_output=True,
                          text=True, timeout=60)


def test_doc_option_and_its_old_name():
    r = run_py("import argparse, tool_common as t\n"
               "ap = argparse.ArgumentParser(); t.add_doc_option(ap)\n"
               "print(ap.parse_args(['--doc', 'a.md']).doc, ap.parse_args(['--readme', 'b.md']).doc,"
               " ap.parse_args([]).doc)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["a.md", "b.md", "None"]


def test_write_between_names_a_file_without_the_markers(tmp_path):
    f = tmp_path / "doc.md"
    f.write_text("before\n<!-- t -->\nold\n<!-- /t -->\nafter\n")
    r = run_py("import tool_common as t; t.write_between(%r, 't', 'new')" % str(f))
    assert r.returncode == 0, r.stderr
    assert f.read_text() == "before\n<!-- t -->\nnew\n<!-- /t -->\nafter\n"
    r = run_py("import tool_common as t; t.write_between(%r, 'u', 'new')" % str(f))
    assert r.returncode != 0 and str(f) in r.stderr and "<!-- u -->" in r.stderr
    assert f.read_text() == "before\n<!-- t -->\nnew\n<!-- /t -->\nafter\n"


@pytest.mark.skipif(not BUILD_LIB.exists(), reason="no build/src/libhandtrack.so in this tree")
def test_a_tool_script_finds_the_build_trees_library(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HANDTRACK_LIBRARY"}
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- init-synth-table -->\nold\n<!-- /init-synth-table -->\ny\n")
    r = subprocess.run([sys.executable, str(TOOLS / "init_experiment.py"), "--frames",
                        "1", "--seed", "3", "--readme", str(doc)], capture_output=True,
                       text=True, env=env, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| 3 |")]
    assert len(rows) == 2 and rows[-1].startswith("| 3 | 0..60 deg | 1 |"), r.stdout
    assert "Renderer: " in r.stdout
    text = doc.read_text()
    assert "old" not in text and rows[-1] in text and text.startswith("x\n<!-- init-synth")


@pytest.mark.skipif(not BUILD_LIB.exists(), reason="no build/src/libhandtrack.so in this tree")
def test_bench_outputs_measures_every_row_and_writes_its_table(cli, tmp_path):
    pytest.importorskip("rerun")
    pytest.importorskip("dask.distributed")
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- outputs-table -->\nold\n<!-- /outputs-table -->\ny\n")
    r = subprocess.run([sys.executable, str(TOOLS / "bench_outputs.py"), "--frames", "3",
                        "--sequences", "2", "--seq-frames", "2", "--reps", "1", "--out",
                        str(tmp_path / "out"), "--httrack", cli, "--doc", str(doc)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if line.startswith("| ") and
            not line.startswith("| what")]
    assert len(rows) == 7, r.stdout
    assert [row.split(" | ")[1] for row in rows] == ["3"] * 4 + ["4"] * 3
    assert all(row.split(" | ")[-1].strip(" |").endswith("KB") for row in rows[1:4])
    assert sum("poses identical" in row for row in rows) == 2
    text = doc.read_text()
    assert "old" not in text and rows[-1] in text


def capsule_distance(p, a, b, r):
    """Exact signed distance from points p to a capsule of radius r."""
    ab = b - a
    s = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
    return np.linalg.norm(p - (a + s[:, None] * ab), axis=1) - r


def write_hmodel_frames(folder, offset, rng):
    """8 frames of a two-block sphere-mesh in real_frames.py's hadjust layout
    (C.txt, R.txt, B.txt in htrack's world, y up; depth.png and mask.png of
    its surface ray-cast exactly at the hadjust camera, 0-based centre
    (159, 119), f = 287.26): a capsule of radius 9 mm and a cone from 12 to
    6 mm, moved about from frame to frame."""
    from PIL import Image

    f, cx, cy = 287.26, 159.0, 119.0
    v, u = np.mgrid[0:240, 0:320]
    rays = np.stack([(u - cx) / f, -(v - cy) / f, np.ones_like(u, dtype=float)], -1)
    for k in range(1, 9):
        c = np.array([[0, 0, 0], [0, 60, 0], [30, -20, 5], [30, 40, 10]], float)
        c += rng.uniform(-30, 30, size=3) * [1, 1, 0.5]
        r = np.array([9.0, 9.0, 12.0, 6.0])
        blocks = [(0, 1, 32767), (2, 3, 32767)]
        world = c  # htrack's world: camera = world + offset
        cam = world + offset
        depth = np.full(rays.shape[:2], np.inf)
        for a, b, _ in blocks:  # dense spheres along each block, ray-cast exactly
            for w in np.linspace(0, 1, 400):
                cc, rr = (1 - w) * cam[a] + w * cam[b], (1 - w) * r[a] + w * r[b]
                # |t d - cc|^2 = rr^2 with d the ray (z = 1): t = depth
                dd = (rays ** 2).sum(-1)
                bq = (rays @ cc)
                disc = bq ** 2 - dd * (cc @ cc - rr ** 2)
                t = np.where(disc >= 0, (bq - np.sqrt(np.maximum(disc, 0))) / dd, np.inf)
                depth = np.minimum(depth, t)
        d = np.where(np.isfinite(depth), np.round(depth), 0).astype(np.uint16)
        out = folder / str(k)
        out.mkdir(parents=True)
        Image.fromarray(d).save(out / "depth.png")
        Image.fromarray(((d > 0) * 255).astype(np.uint8)).save(out / "mask.png")
        (out / "C.txt").write_text("4\n" + " ".join("%.6f" % x for x in world.ravel()))
        (out / "R.txt").write_text("4\n" + " ".join("%.6f" % x for x in r))
        (out / "B.txt").write_text("2\n" + " ".join("%d" % x for b in blocks for x in b))


def test_real_frames_peer_placement_finds_a_known_translation(tmp_path):
    """real_frames.py's sphere-mesh distance against the exact distance to a
    capsule, and its placement of htrack's world in the camera: from frames
    ray-cast here at a known translation, it finds that translation within
    0.5 mm, and the ray-cast surface lies on the placed mesh."""
    sys.path.insert(0, str(TOOLS))
    import real_frames as rf

    rng = np.random.default_rng(5)
    c = np.array([[0, 0, 0], [0, 60, 0]], float)
    cs, rs = rf.hmodel_surface(c, np.array([9.0, 9.0]), np.array([[0, 1, 32767]]))
    p = rng.uniform(-40, 100, size=(2000, 3))
    got, want = rf.surface_distance(p, cs, rs), capsule_distance(p, c[0], c[1], 9.0)
    outside = want > 0
    assert np.abs(got[outside] - want[outside]).max() < 0.1
    offset = np.array([3.0, -70.0, 400.0])
    write_hmodel_frames(tmp_path, offset, rng)
    found, dist = rf.hmodel_placement(str(tmp_path))
    print("placement found", found, "mean |d| per frame", [round(float(np.abs(d).mean()), 3)
                                                           for d in dist])
    assert np.abs(found - offset).max() < 0.5
    assert all(np.mean(np.abs(d) <= 1.5) > 0.95 for d in dist)


def test_init_experiment_forearm_is_the_exact_capsule_and_sends_init_to_one_end():
    """init_experiment.py --forearm's capsule against the exact distance to
    it: every depth it returns lies on the capsule and nothing of it lies
    nearer along the ray; every ray it misses passes farther than the
    radius from the axis; the side and an end cap both show. A frame with
    the forearm merged in makes ht_initialize() take its hypotheses from
    the fingers' end alone (600 of them). A hand axis that leads towards
    the camera bends the forearm into the image's plane, unless any_way."""
    sys.path.insert(0, str(TOOLS))
    import handtrack as ht
    import init_experiment as ie

    cam = ht.Camera(80, 60, 200.0, 200.0, 40.0, 30.0)
    a, b, r = np.array([-30.0, -10.0, 400.0]), np.array([40.0, 25.0, 470.0]), 20.0
    z = ie.capsule_depth(cam, a, b, r).ravel()
    v, u = np.mgrid[0:60, 0:80]
    rays = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones(u.shape)],
                    -1).reshape(-1, 3)
    hit = z > 0
    p = rays[hit] * z[hit, None]
    assert hit.sum() > 300 and (~hit).sum() > 300
    assert np.abs(capsule_distance(p, a, b, r)).max() < 1e-6
    assert (capsule_distance(p * (1 - 1e-4), a, b, r) > 0).all()  # 0.04 mm nearer: outside
    s = ((p - a) @ (b - a)) / ((b - a) @ (b - a))
    assert (s < 0).any() and ((s > 0) & (s < 1)).any()  # a cap and the side
    dirs = rays[~hit] / np.linalg.norm(rays[~hit], axis=1, keepdims=True)
    seg = a + np.linspace(0, 1, 2001)[:, None] * (b - a)
    along = seg @ dirs.T  # (2001, misses): each axis point's distance to each missed ray
    off = np.sqrt(np.maximum((seg ** 2).sum(1)[:, None] - along ** 2, 0))
    assert off.min() > r - 0.01

    cam = ht.Camera.default()
    # a hand whose axis (middle MCP to wrist) leads towards the camera: the
    # forearm bends into the image's plane (no point of it nearer than the
    # wrist by more than the radius), unless any_way
    for rx in (0.8, -0.8):
        arr = ht.Pose().as_array().copy()  # the default pose turned about x
        arr[3] = rx
        tilted = ht.Pose(arr)
        k = ht.keypoints(tilted)
        wrist = k[ht.KEYPOINT_NAMES.index("wrist")]
        if (wrist - k[ht.KEYPOINT_NAMES.index("middle_mcp")])[2] < -20:
            break
    else:
        raise AssertionError("no tilt leads towards the camera")
    empty = np.zeros((cam.height, cam.width), np.uint16)
    for any_way in (False, True):
        arm = ie.with_forearm(cam, empty, tilted, any_way)
        z = arm[arm > 0].astype(float)
        print("forearm any_way=%s: %d pixels, nearest %.0f mm, wrist at %.0f mm"
              % (any_way, z.size, z.min(), wrist[2]))
        assert z.size > 500
        if any_way:
            assert z.min() < wrist[2] - ie.FOREARM_RADIUS_MM - 50
        else:
            assert z.min() >= wrist[2] - ie.FOREARM_RADIUS_MM - 1

    pose = ht.Pose()
    with ht.Tracker(cam) as t:
        depth = t.render_depth([pose])[0]
        framed = ie.with_forearm(cam, depth, pose)
        assert ((framed > 0) & (depth == 0)).sum() > 500  # the forearm shows
        assert (framed[depth > 0] <= depth[depth > 0]).all()
        _, info = ht.segment_hand(cam, framed)
        assert info["forearm_pixels"] >= 0.1 * info["pixels"]
        _, st = t.initialize(framed)
        assert st["hypotheses"] == 600


def test_real_frames_init_ab_times_two_libraries_on_the_same_frames(tmp_path):
    """init-ab on 8 frames of the model in the hadjust layout, this build
    against itself as the baseline: a row per frame with both medians, their
    ratio and the coverage (the model's own frames: at least 90% of the
    hand within 10 mm), the table between its markers; a baseline that is
    not a file and --rounds 0 are refused before anything runs."""
    import handtrack as ht
    from PIL import Image

    sys.path.insert(0, str(TOOLS))
    import real_frames as rf

    lib = os.environ.get("HANDTRACK_LIBRARY") or str(BUILD_LIB)
    if not os.path.isfile(lib):
        pytest.skip("no library to time")
    rng = np.random.default_rng(5)
    with ht.Tracker(rf.HADJUST_CAMERA) as t:
        for k in range(1, 9):
            x, y = rng.uniform(-20, 20, 2)
            p = ht.Pose(palm_tx=x, palm_ty=y, palm_tz=rng.uniform(380, 460),
                        index_mcp_flex=rng.uniform(0, 0.8))
            (tmp_path / str(k)).mkdir()
            Image.fromarray(t.render_depth([p])[0]).save(tmp_path / str(k) / "depth.png")
    doc = tmp_path / "doc.md"
    doc.write_text("x\n<!-- init-ab-table -->\nold\n<!-- /init-ab-table -->\ny\n")
    script = str(TOOLS / "real_frames.py")
    env = dict(os.environ, HANDTRACK_LIBRARY=lib)
    for bad, what in ((["init-ab", str(tmp_path), str(tmp_path / "none.so")], "not a file"),
                      (["init-ab", str(tmp_path), lib, "--rounds", "0"], "--rounds")):
        r = subprocess.run([sys.executable, script] + bad, capture_output=True, text=True,
                           env=env, timeout=60)
        assert r.returncode == 2 and what in r.stderr, r.stderr
    r = subprocess.run([sys.executable, script, "init-ab", str(tmp_path), lib, "--rounds", "1",
                        "--doc", str(doc)], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = [line for line in r.stdout.splitlines() if re.match(r"\| [1-8] \|", line)]
    assert len(rows) == 8, r.stdout
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        base, now = (float(c.split()[0]) for c in cells[1:3])
        assert base > 0 and now > 0
        # the ratio of the unrounded medians: within what the cells' rounding
        # to 0.01 s, and its own to 0.01, allow
        lo, hi = (now - 0.005) / (base + 0.005), (now + 0.005) / (base - 0.005)
        assert lo - 0.005 <= float(cells[3]) <= hi + 0.005, row
        covered = [float(x.rstrip("%")) for x in cells[4].split(" / ")]
        assert min(covered) >= 90, row
    assert "1 alternating runs of each" in r.stdout
    text = doc.read_text()
    assert "old" not in text and rows[0] in text


def test_evals_experiment_try_weighs_a_setting_against_the_default(cli, tmp_path):
    """--try OPTIONS: the default and each OPTIONS tracked over the same
    sequences, one row each, the options reaching `httrack track` (one
    round a frame takes fewer evaluations than up to six); and --try alone
    (no --doc: its table is never written to a doc)."""
    sys.path.insert(0, str(TOOLS))
    try:
        import evals_experiment as E
    finally:
        sys.path.remove(str(TOOLS))
    groups = [("paper", "paper sequence, 2 sequences",
               [("paper", []), ("paper-n1", E.NOISE + ["1"])])]
    text = E.try_table(cli, str(tmp_path), 3, ["--alternations 1"], groups)
    rows = [r.split(" | ") for r in text.splitlines()[2:]]
    assert [r[1] for r in rows] == ["default", "`--alternations 1`"], text
    evals = [float(r[2]) for r in rows]
    assert evals[1] < evals[0], text
    for r in rows:  # two sequences' figures in each "each" column
        assert len(r[4].split()) == 2 and len(r[6].split()) == 2, text
    assert (tmp_path / "run-paper-n1-alternations-1" / "eval.json").exists()
    r = subprocess.run([sys.executable, str(TOOLS / "evals_experiment.py"), "--try",
                        "--alternations 1", "--doc", str(tmp_path / "d.md"), "--httrack", cli],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--try makes its own table alone" in r.stderr, r.stderr
