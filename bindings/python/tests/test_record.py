"""python -m handtrack.record: a Rerun recording of a tracking run, read
back with Rerun's own reader (rerun.chunk.RrdReader) and compared with the
run's files read by numpy and PIL (not by the binding), and with a numpy
back-projection of the depth PNGs."""

import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

rr = pytest.importorskip("rerun", reason="rerun-sdk not installed (pip install .[viewer])")
rrd_reader = pytest.importorskip("rerun.chunk", reason="rerun-sdk without rerun.chunk.RrdReader")

from handtrack import record  # noqa: E402

FAST = ["--alternations", "1", "--max-evals-palm", "120", "--max-evals-fingers", "240"]
FRAMES = 5


@pytest.fixture(scope="module")
def run(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("record")
    seq, out = d / "seq", d / "out"
    subprocess.run([cli, "synth", "-q", "-o", str(seq), "-n", str(FRAMES)], check=True,
                   capture_output=True)
    subprocess.run([cli, "track", str(seq), "-o", str(out), "-q", *FAST], check=True,
                   capture_output=True)
    return seq, out


def read_rrd(path):
    """{entity path: {frame: {component column: value}}} of the recording's
    data store (static data under frame None)."""
    reader = rrd_reader.RrdReader(path)
    out = {}
    for chunk in reader.stream():
        if chunk.entity_path.startswith("/__"):
            continue  # the recording's own properties
        rb = chunk.to_record_batch()
        names = rb.schema.names
        frames = rb.column("frame").to_pylist() if "frame" in names else [None] * rb.num_rows
        for r, f in enumerate(frames):
            row = out.setdefault(chunk.entity_path, {}).setdefault(f, {})
            for n in names:
                if ":" in n:
                    row[n.split(":", 1)[1]] = rb.column(n)[r].as_py()
    return out


def csv_rows(path):
    """A CSV's rows as dicts of floats (text cells as they are)."""
    import csv

    def num(v):
        try:
            return float(v)
        except ValueError:
            return v

    with open(path, newline="") as f:
        return [{k: num(v) for k, v in r.items()} for r in csv.DictReader(f)]


def numpy_cloud(seq, i, lo=100, hi=2000):
    """Frame i's pixels in [lo, hi] mm back-projected: X = (u - cx) Z / fx."""
    import json

    cam = json.load(open(os.path.join(seq, "camera.json")))
    z = np.asarray(Image.open(os.path.join(seq, "depth", "%06d.png" % i))).astype(np.float64)
    v, u = np.nonzero((z >= lo) & (z <= hi))
    zz = z[v, u]
    return np.stack([(u - cam["cx"]) * zz / cam["fx"], (v - cam["cy"]) * zz / cam["fy"], zz], 1)


@pytest.fixture(scope="module")
def recording(run, tmp_path_factory):
    seq, out = run
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    info = record.record(str(seq), str(out), str(path))
    return info, read_rrd(str(path))


def test_every_entity_is_on_every_frame(recording):
    info, data = recording
    per_frame = ["/world/observed", "/world/model", "/world/track/keypoints",
                 "/world/track/bones", "/world/truth/keypoints", "/world/truth/bones",
                 "/stats/cost", "/stats/points", "/stats/evaluations", "/stats/t_total_s",
                 "/error/keypoint_mean_mm", "/error/keypoint_max_mm"]
    for e in per_frame:
        assert e in data, "%s missing; the recording has %s" % (e, sorted(data))
        assert sorted(data[e]) == list(range(FRAMES)), e
    assert list(data["/world/camera"]) == [None]  # static
    assert info["frames"] == FRAMES
    assert "/status" not in data  # every frame was tracked


def test_keypoints_bones_and_series_are_the_runs_files(run, recording):
    seq, out = run
    _, data = recording
    track = np.loadtxt(out / "keypoints.csv", delimiter=",", skiprows=1)[:, 1:].reshape(-1, 21, 3)
    truth = np.loadtxt(seq / "keypoints.csv", delimiter=",", skiprows=1)[:, 1:].reshape(-1, 21, 3)
    stats = csv_rows(out / "stats.csv")
    err = np.linalg.norm(track - truth, axis=2)
    for i in range(FRAMES):
        got = np.array(data["/world/track/keypoints"][i]["positions"])
        np.testing.assert_allclose(got, track[i], atol=1e-3)  # float32 in the recording
        np.testing.assert_allclose(np.array(data["/world/truth/keypoints"][i]["positions"]),
                                   truth[i], atol=1e-3)
        strips = np.array(data["/world/track/bones"][i]["strips"])
        assert strips.shape == (20, 2, 3)
        # each finger a chain from the wrist: index_mcp's bone starts at the wrist
        np.testing.assert_allclose(strips[4], track[i][[0, 5]], atol=1e-3)
        np.testing.assert_allclose(strips[5], track[i][[5, 6]], atol=1e-3)
        assert data["/stats/cost"][i]["scalars"] == pytest.approx([stats[i]["cost"]])
        evals = stats[i]["evals_palm"] + stats[i]["evals_fingers"]
        assert data["/stats/evaluations"][i]["scalars"] == [evals]
        assert data["/error/keypoint_max_mm"][i]["scalars"] == pytest.approx([err[i].max()])
        assert data["/error/keypoint_mean_mm"][i]["scalars"] == pytest.approx([err[i].mean()])


def test_the_observed_cloud_is_the_depth_back_projected(run, recording):
    seq, _ = run
    _, data = recording
    for i in range(FRAMES):
        got = np.array(data["/world/observed"][i]["positions"])
        want = numpy_cloud(seq, i)
        assert got.shape == want.shape, i
        np.testing.assert_allclose(got, want, atol=0.01)


def test_the_model_surface_lies_on_the_observed_hand_where_tracking_is_good(run, recording):
    from scipy.spatial import cKDTree

    seq, out = run
    _, data = recording
    # frame 0 starts from the ground truth, so the fitted model is on the hand
    model = np.array(data["/world/model"][0]["positions"])
    obs = np.array(data["/world/observed"][0]["positions"])
    assert len(model) > 1000
    d, _ = cKDTree(obs).query(model)
    assert np.median(d) < 2.0 and np.percentile(d, 90) < 5.0, np.percentile(d, [50, 90])
    # the control: the same hand 20 mm further away is not where the model is
    d_off, _ = cKDTree(obs + [0, 0, 20.0]).query(model)
    assert np.median(d_off) > 10.0, np.median(d_off)


def test_frames_records_a_part(run, tmp_path):
    seq, out = run
    info = record.record(str(seq), str(out), str(tmp_path / "part.rrd"), frames=(1, 3))
    data = read_rrd(str(tmp_path / "part.rrd"))
    assert info["frames"] == 2
    assert sorted(data["/world/model"]) == [1, 2]
    assert sorted(data["/stats/cost"]) == [1, 2]


def test_a_mask_file_limits_the_observed_points_as_in_httrack_track(run, tmp_path):
    import shutil

    seq, out = run
    masked = tmp_path / "seq"
    shutil.copytree(seq, masked)
    (masked / "mask").mkdir()
    z = np.asarray(Image.open(seq / "depth" / "000001.png"))
    mask = np.zeros(z.shape, np.uint8)
    mask[:, : z.shape[1] // 2 + 7] = 255  # the left part of the image only
    Image.fromarray(mask).save(masked / "mask" / "000001.png")
    record.record(str(masked), str(out), str(tmp_path / "m.rrd"), frames=(0, 2))
    data = read_rrd(str(tmp_path / "m.rrd"))
    want = numpy_cloud(seq, 1)
    u = np.rint(want[:, 0] * 285.0 / want[:, 2] + 160.0)  # the pixel column back
    want = want[u < z.shape[1] // 2 + 7]
    assert 0 < len(want) < len(numpy_cloud(seq, 1))
    np.testing.assert_allclose(np.array(data["/world/observed"][1]["positions"]), want,
                               atol=0.01)
    assert len(data["/world/observed"][0]["positions"]) == len(numpy_cloud(seq, 0))


def python(*args):
    return subprocess.run([sys.executable, "-m", "handtrack.record", *map(str, args)],
                          capture_output=True, text=True)


def test_the_command_line_writes_the_file_and_says_so(run, tmp_path):
    seq, out = run
    r = python(seq, out, "-o", tmp_path / "cli.rrd", "-q")
    assert r.returncode == 0, r.stderr
    assert "record: %d frames" % FRAMES in r.stdout
    assert sorted(read_rrd(str(tmp_path / "cli.rrd"))["/world/observed"]) == list(range(FRAMES))


def test_missing_folders_and_misuse_are_clear(run, tmp_path):
    seq, out = run
    r = python(tmp_path / "nope", out, "-o", tmp_path / "x.rrd")
    assert r.returncode == 1 and "SEQ" in r.stderr and "no such folder" in r.stderr
    r = python(seq, tmp_path / "nope", "-o", tmp_path / "x.rrd")
    assert r.returncode == 1 and "RESULT" in r.stderr and "no such folder" in r.stderr
    (tmp_path / "empty").mkdir()
    r = python(seq, tmp_path / "empty", "-o", tmp_path / "x.rrd")
    assert r.returncode == 1 and "no poses.csv" in r.stderr
    r = python(seq, out)  # no -o
    assert r.returncode == 2 and "-o" in r.stderr
    r = python(seq, out, "-o", tmp_path / "x.rrd", "--frames", "3:1")
    assert r.returncode == 2 and "--frames" in r.stderr
    assert not (tmp_path / "x.rrd").exists()
    r = python("--help")
    assert r.returncode == 0 and "example:" in r.stdout and "rerun run.rrd" in r.stdout
