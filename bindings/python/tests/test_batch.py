"""python -m handtrack.batch: sequences tracked as Dask tasks give, byte for
byte, what `httrack track` gives one by one; a failing sequence is reported
while the others complete; a second run skips complete results and
completes an interrupted one; the summary's errors are `httrack eval`'s."""

import json
import os
import shutil
import subprocess
import sys

import pytest

pytest.importorskip("dask.distributed", reason="dask[distributed] not installed (.[batch])")

from handtrack import batch  # noqa: E402

# small budgets, and no re-initialisation (the slow part on a moving hand)
FAST = ["--alternations", "1", "--max-evals-palm", "120", "--max-evals-fingers", "240",
        "--reinit-below", "0"]
NAMES = ["s1", "s2", "s3", "s4"]
RESULT_FILES = ["keypoints.csv", "poses.csv", "run.json", "stats.csv"]


def run_batch(*args, env=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "handtrack.batch", *map(str, args)],
                          capture_output=True, text=True, env=e, stdin=subprocess.DEVNULL)


def stats_without_times(path):
    """stats.csv with its wall-clock columns (t_*_s) left out: the rest is
    the same in two runs of one sequence."""
    lines = open(path).read().splitlines()
    header = lines[0].split(",")
    keep = [i for i, n in enumerate(header) if n not in batch.TIME_COLUMNS]
    assert len(keep) == len(header) - len(batch.TIME_COLUMNS)
    return [[r.split(",")[i] for i in keep] for r in lines]


def assert_same_results(a, b):
    assert sorted(os.listdir(a)) == sorted(os.listdir(b)) == RESULT_FILES
    for f in ("poses.csv", "keypoints.csv", "run.json"):
        assert open(os.path.join(a, f), "rb").read() == open(os.path.join(b, f), "rb").read(), f
    assert stats_without_times(os.path.join(a, "stats.csv")) == \
        stats_without_times(os.path.join(b, "stats.csv"))


@pytest.fixture(scope="module")
def dataset(cli, tmp_path_factory):
    """4 short synthetic sequences (3 frames, each moving differently) and
    each one's results from `httrack track`, one by one."""
    d = tmp_path_factory.mktemp("batch")
    for k, name in enumerate(NAMES, 1):
        subprocess.run([cli, "synth", "-q", "-o", str(d / "data" / name), "-n", "3",
                        "--motion-mm", str(2 * k), "--motion-deg", str(k), "--seed", str(k)],
                       check=True, capture_output=True)
        subprocess.run([cli, "track", str(d / "data" / name), "-o", str(d / "ref" / name), "-q",
                        *FAST], check=True, capture_output=True)
    return d


@pytest.fixture(scope="module")
def batch_run(dataset):
    r = run_batch(dataset / "data", "-o", dataset / "out", "--workers", "2", *FAST)
    return r, dataset / "out"


def test_two_workers_give_the_clis_files_bit_for_bit(dataset, batch_run):
    r, out = batch_run
    assert r.returncode == 0, r.stderr
    for name in NAMES:
        assert_same_results(out / name, dataset / "ref" / name)
    assert "4 sequences, 4 tracked, 0 skipped, 0 failed" in r.stdout


def test_the_summary_has_httrack_evals_errors(cli, dataset, batch_run, tmp_path):
    _, out = batch_run
    rows = {r["sequence"]: r for r in batch.csv.DictReader(open(out / "summary.csv"))}
    assert sorted(rows) == NAMES
    for name in NAMES:
        ref = tmp_path / name  # eval writes its files into the result: a copy
        shutil.copytree(dataset / "ref" / name, ref)
        e = subprocess.run([cli, "eval", str(ref), str(dataset / "data" / name), "--json"],
                           check=True, capture_output=True, text=True)
        s = json.loads(e.stdout)["summary"]
        row = rows[name]
        assert row["status"] == "done" and int(row["frames"]) == s["frames"] == 3
        assert float(row["kp_mean_mm"]) == pytest.approx(s["keypoint_error_mean_mm"], rel=1e-5)
        assert float(row["kp_max_mm"]) == pytest.approx(s["keypoint_error_max_mm"], rel=1e-5)
        assert float(row["under_20mm"]) == pytest.approx(
            s["frames_with_max_keypoint_error_under"]["20mm"], rel=1e-5)
        assert float(row["middle_pip_rad"]) == pytest.approx(s["middle_pip_error_rad"],
                                                             rel=1e-5, abs=1e-9)
        stats = batch._read_table(str(out / name / "stats.csv"))
        t = stats[1][:, stats[0].index("t_total_s")].mean()
        assert float(row["s_per_frame"]) == pytest.approx(t, rel=1e-5)


def test_a_failing_sequence_is_reported_and_the_others_complete(dataset, tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    for name in ("s1", "s3"):
        os.symlink(dataset / "data" / name, data / name)
    (data / "broken" / "depth").mkdir(parents=True)
    shutil.copy(dataset / "data" / "s1" / "depth" / "000000.png", data / "broken" / "depth")
    (data / "broken" / "camera.json").write_text('{"width": 320}\n')
    r = run_batch(data, "-o", tmp_path / "out", "--workers", "2", *FAST)
    assert r.returncode == 1, r.stderr
    assert "broken failed" in r.stderr and "camera.json" in r.stderr
    assert "1 failed (broken)" in r.stdout
    for name in ("s1", "s3"):
        assert_same_results(tmp_path / "out" / name, dataset / "ref" / name)
    rows = {r["sequence"]: r for r in batch.csv.DictReader(open(tmp_path / "out" / "summary.csv"))}
    assert rows["broken"]["status"] == "failed" and "height" in rows["broken"]["message"]
    assert rows["s1"]["status"] == rows["s3"]["status"] == "done"


def test_a_second_run_skips_the_complete_and_completes_the_interrupted(dataset, batch_run,
                                                                       tmp_path):
    _, first = batch_run
    out = tmp_path / "out"
    shutil.copytree(first, out)
    # s2 as a run killed outright leaves it: its last frame's rows, and the
    # end of the stats line before, not yet written
    for f in ("poses.csv", "keypoints.csv"):
        lines = open(out / "s2" / f).read().splitlines(True)
        open(out / "s2" / f, "w").write("".join(lines[:-1]))
    stats = open(out / "s2" / "stats.csv").read().splitlines(True)
    open(out / "s2" / "stats.csv", "w").write("".join(stats[:-1]) + stats[-1][:10])
    assert batch.result_state(dataset / "data" / "s2", out / "s2") == "partial"
    assert batch.result_state(dataset / "data" / "s1", out / "s1") == "complete"
    before = {n: os.stat(out / n / "poses.csv").st_mtime_ns for n in NAMES}
    r = run_batch(dataset / "data", "-o", out, "--workers", "2", *FAST)
    assert r.returncode == 0, r.stderr
    assert "4 sequences, 1 tracked, 3 skipped, 0 failed" in r.stdout
    rows = {r["sequence"]: r for r in batch.csv.DictReader(open(out / "summary.csv"))}
    assert [rows[n]["status"] for n in NAMES] == ["skipped", "resumed", "skipped", "skipped"]
    for n in ("s1", "s3", "s4"):
        assert os.stat(out / n / "poses.csv").st_mtime_ns == before[n]  # not touched
    for n in NAMES:
        assert_same_results(out / n, dataset / "ref" / n)


def test_other_options_on_the_same_output_are_refused(dataset, batch_run, tmp_path):
    _, first = batch_run
    out = tmp_path / "out"
    shutil.copytree(first, out)
    r = run_batch(dataset / "data", "-o", out, "--cost", "d2")
    assert r.returncode == 2
    assert "--force" in r.stderr and "--cost d2" in r.stderr
    # ... unless --force, which tracks the sequences again with them (one
    # sequence here, to be quick)
    one = tmp_path / "one"
    shutil.copytree(dataset / "data" / "s1", one / "s1")
    r = run_batch(one, "-o", out, "--force", "--workers", "1", *FAST, "--fd-weight", "0.5")
    assert r.returncode == 0, r.stderr
    assert "1 sequences, 1 tracked, 0 skipped, 0 failed" in r.stdout
    assert "--fd-weight" in (out / "batch.json").read_text()


def test_result_state_wants_every_row_and_the_same_sequence(dataset, tmp_path):
    ref = dataset / "ref" / "s1"
    assert batch.result_state(dataset / "data" / "s1", ref) == "complete"
    assert batch.result_state(dataset / "data" / "s2", ref) == "partial"  # another sequence
    assert batch.result_state(dataset / "data" / "s1", tmp_path / "none") == "absent"
    cut = tmp_path / "cut"
    shutil.copytree(ref, cut)
    text = open(cut / "keypoints.csv").read()
    open(cut / "keypoints.csv", "w").write(text[:-1])  # the last line not ended
    assert batch.result_state(dataset / "data" / "s1", cut) == "partial"
    os.remove(cut / "run.json")
    assert batch.result_state(dataset / "data" / "s1", cut) == "partial"


def test_misuse_and_missing_things_are_clear(dataset, tmp_path):
    r = run_batch(tmp_path / "nope", "-o", tmp_path / "out")
    assert r.returncode == 1 and "no such folder" in r.stderr
    r = run_batch(dataset / "data" / "s1", "-o", tmp_path / "out")
    assert r.returncode == 2 and "is a sequence itself" in r.stderr
    (tmp_path / "empty").mkdir()
    r = run_batch(tmp_path / "empty", "-o", tmp_path / "out")
    assert r.returncode == 1 and "no sequence folder" in r.stderr
    r = run_batch(dataset / "data", "-o", tmp_path / "out", "--resume")
    assert r.returncode == 2 and "batch's own" in r.stderr
    r = run_batch(dataset / "data", "-o", dataset / "data" / "s1" / "res")
    assert r.returncode == 2 and "inside a sequence" in r.stderr
    r = run_batch(dataset / "data", "-o", tmp_path / "out", "--workers", "0")
    assert r.returncode == 2 and "--workers" in r.stderr
    r = run_batch(dataset / "data", "-o", tmp_path / "out",
                  env={"HANDTRACK_CLI": str(tmp_path / "no-httrack")})
    assert r.returncode == 1
    assert "cannot find httrack" in r.stderr and "HANDTRACK_CLI: %s" % (tmp_path / "no-httrack") \
        in r.stderr
    r = run_batch(dataset / "data", "-o", tmp_path / "out2", "--workers", "1", "--no-such")
    assert r.returncode == 2 and "unknown option '--no-such'" in r.stderr
    r = run_batch("--help")
    assert r.returncode == 0 and "example:" in r.stdout and "--scheduler" in r.stdout


def test_the_cli_is_looked_for_beside_the_library_then_on_path(tmp_path):
    places = batch.cli_candidates(environ={})
    assert [p for p, _ in places][-1] == "PATH"
    assert any(p.startswith("beside the library") for p, _ in places)
    with pytest.raises(batch.BatchError) as e:
        batch.find_cli(environ={"HANDTRACK_CLI": str(tmp_path / "x")})
    assert "HANDTRACK_CLI: %s (no such executable)" % (tmp_path / "x") in str(e.value)
