"""httrack track with SEQ/mask/NNNNNN.png: a frame's mask decides its hand.

On synthetic frames (the hand alone) a mask equal to the hand's pixels
changes nothing, bit for bit, whatever its bit depth; an all-zero mask makes
a frame without hand; a frame without a mask file is tracked as usual; a
mask of the wrong size or colour type is refused before frame 0; a broken
one fails its frame only."""

import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import handtrack as ht

FAST = ["--backend", "c", "--alternations", "1", "--max-evals-palm", "60",
        "--max-evals-fingers", "120", "-q"]


@pytest.fixture(scope="module")
def seq(cli, tmp_path_factory):
    d = tmp_path_factory.mktemp("masks") / "seq"
    subprocess.run([cli, "synth", "-q", "-o", str(d), "--frames", "4"], check=True)
    return d


@pytest.fixture(scope="module")
def plain(cli, seq, tmp_path_factory):
    out = tmp_path_factory.mktemp("masks") / "plain"
    subprocess.run([cli, "track", str(seq), "-o", str(out)] + FAST, check=True)
    return out


def track(cli, seq, out):
    return subprocess.run([cli, "track", str(seq), "-o", str(out)] + FAST, capture_output=True,
                          text=True)


def statuses(out):
    return [line.split(",")[1] for line in (out / "stats.csv").read_text().splitlines()[1:]]


def with_masks(seq, tmp_path, masks):
    """A copy of seq with mask/NNNNNN.png for each (frame, PIL image)."""
    d = tmp_path / "seq"
    shutil.copytree(seq, d)
    (d / "mask").mkdir()
    for i, img in masks.items():
        img.save(d / "mask" / ("%06d.png" % i))
    return d


def test_a_mask_of_the_hand_changes_nothing_and_an_empty_one_removes_it(cli, seq, plain,
                                                                        tmp_path):
    s = ht.Sequence(seq)
    hand = [s[i] > 0 for i in range(4)]
    masks = {0: Image.fromarray((hand[0] * 255).astype(np.uint8)),       # 8-bit
             1: Image.fromarray(hand[1]).convert("1"),                    # 1-bit
             2: Image.fromarray(hand[2].astype(np.uint16))}  # 16-bit, 0 and 1
    d = with_masks(seq, tmp_path, masks)
    for i in range(3):
        assert (np.asarray(Image.open(d / "mask" / ("%06d.png" % i))) > 0).sum() == hand[i].sum()
    out = tmp_path / "out"
    r = track(cli, d, out)
    assert r.returncode == 0, r.stderr
    assert (out / "poses.csv").read_bytes() == (plain / "poses.csv").read_bytes()

    # frame 2's mask empty: a frame without hand; frame 3 has no mask file
    masks[2] = Image.fromarray(np.zeros_like(hand[2], dtype=np.uint8))
    d2 = with_masks(seq, tmp_path / "b", masks)
    out2 = tmp_path / "out2"
    r = track(cli, d2, out2)
    assert statuses(out2) == ["HT_OK", "HT_OK", "HT_ERR_NO_HAND", "HT_OK"], r.stderr
    p, q = ht.read_poses_csv(out2 / "poses.csv"), ht.read_poses_csv(plain / "poses.csv")
    assert np.array_equal(p[:2], q[:2])
    assert np.array_equal(p[2], p[1])  # the lost frame carries the pose before


@pytest.mark.parametrize("img, needle", [
    (Image.new("L", (10, 10)), "mask is 10x10, the camera says 320x240"),
    (Image.new("RGB", (320, 240)), "is 8-bit RGB, expected a grayscale mask PNG"),
])
def test_a_wrong_mask_is_one_error_before_frame_0(cli, seq, tmp_path, img, needle):
    d = with_masks(seq, tmp_path, {1: img})
    r = track(cli, d, tmp_path / "out")
    assert r.returncode == 1
    assert needle in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not (tmp_path / "out").exists()


def test_a_broken_mask_fails_its_frame_only(cli, seq, tmp_path):
    s = ht.Sequence(seq)
    d = with_masks(seq, tmp_path, {0: Image.fromarray(((s[0] > 0) * 255).astype(np.uint8))})
    (d / "mask" / "000002.png").write_bytes((d / "mask" / "000000.png").read_bytes()[:60])
    out = tmp_path / "out"
    r = track(cli, d, out)
    assert r.returncode == 1
    assert "frame 2 skipped" in r.stderr and "000002.png" in r.stderr
    assert statuses(out) == ["HT_OK", "HT_OK", "HT_ERR_FORMAT", "HT_OK"]
