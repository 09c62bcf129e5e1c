"""httrack overlay --video: the pictures joined into an MP4 through ffmpeg
(ffprobe and ffmpeg's own decoder are the oracle: frame count, size, rate,
and each frame matched back to its PNG) or into a GIF without ffmpeg (read
back with PIL); one crop for the whole run, the union of the frames' own;
an odd side padded for yuv420p; skipped frames left out; and a missing or
failing ffmpeg an error (exit 1) that leaves the PNGs and no video file."""

import os
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

import handtrack as ht

GAP = 4
FRAMES = 8
needs_ffmpeg = pytest.mark.skipif(
    shutil.which("ffmpeg") is None or shutil.which("ffprobe") is None,
    reason="ffmpeg/ffprobe missing (tools/setup_env.sh installs Debian's ffmpeg)")


@pytest.fixture(scope="module")
def seq(cli, tmp_path_factory):
    """A moving hand, so that the frames' own crops differ; the sequence's
    poses.csv (its truth) serves as the result to draw."""
    d = tmp_path_factory.mktemp("video") / "seq"
    subprocess.run([cli, "synth", "-q", "-o", str(d), "--frames", str(FRAMES),
                    "--motion-mm", "8", "--motion-deg", "3"], check=True)
    return d


def run(cli, *args, env=None):
    return subprocess.run([cli, "overlay", *map(str, args)], capture_output=True, text=True,
                          env=env)


def crop(model, width, height):
    """The overlay's crop of one frame (x0, y0, x1, y1), inclusive."""
    ys, xs = np.nonzero(model)
    side = max(xs.max() - xs.min(), ys.max() - ys.min()) + 1
    m = max(side // 4, 16)
    return (max(xs.min() - m, 0), max(ys.min() - m, 0),
            min(xs.max() + m, width - 1), min(ys.max() + m, height - 1))


def union_size(seq, frames, zoom=None):
    """The pictures' size under the one-crop rule, from the binding's own
    renderer: the union of the frames' crops, at the zoom for its height."""
    s = ht.Sequence(seq)
    cam = s.camera
    with ht.Tracker(cam, backend="c") as t:
        models = t.render_depth([s.pose(i) for i in frames])
    boxes = np.array([crop(m, cam.width, cam.height) for m in models])
    w = boxes[:, 2].max() - boxes[:, 0].min() + 1
    h = boxes[:, 3].max() - boxes[:, 1].min() + 1
    z = zoom or min(max(-(-360 // h), 1), 8)
    own = {(2 * (b[2] - b[0] + 1) * z + GAP, (b[3] - b[1] + 1) * z) for b in boxes}
    return (2 * w * z + GAP, h * z), own


def pngs(folder):
    return [np.asarray(Image.open(p).convert("RGB"), dtype=float)
            for p in sorted(folder.glob("*.png"))]


def decode(video, width, height):
    """Every frame of a video as RGB, by ffmpeg's decoder."""
    raw = subprocess.run(["ffmpeg", "-v", "error", "-i", str(video), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, check=True).stdout
    return np.frombuffer(raw, np.uint8).reshape(-1, height, width, 3).astype(float)


def matches(frames, pictures):
    """For each frame, the index of the picture it is closest to, and the
    mean absolute difference to it (over the picture's own size)."""
    out = []
    for f in frames:
        d = [np.abs(f[:p.shape[0], :p.shape[1]] - p).mean() for p in pictures]
        out.append((int(np.argmin(d)), min(d)))
    return out


def ffprobe(video):
    r = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
                        "-show_entries",
                        "stream=codec_name,width,height,pix_fmt,r_frame_rate,nb_read_frames",
                        "-of", "default=noprint_wrappers=1", str(video)],
                       capture_output=True, text=True, check=True)
    return dict(line.split("=", 1) for line in r.stdout.split())


def leftovers(folder):
    return sorted(p.name for p in folder.iterdir() if p.is_file())


@needs_ffmpeg
def test_mp4_has_every_frame_in_order_at_one_even_size(cli, seq, tmp_path):
    # frames 1 to 5 at zoom 3 make the union's height odd (checked below),
    # so the padding to an even height for yuv420p is exercised
    n = 5
    (w, h), own = union_size(seq, range(1, 1 + n), zoom=3)
    assert h % 2 == 1, "this test wants an odd picture height: pick other frames or --zoom"
    assert len(own) == n, "the frames' own crops should differ, or the union proves little"
    out, video = tmp_path / "pics", tmp_path / "v.mp4"
    r = run(cli, seq, seq, "-o", out, "-q", "--frames", "1:%d" % (1 + n), "--zoom", "3",
            "--video", video, "--fps", "12")
    assert r.returncode == 0, r.stderr
    assert "video: %s, %d frames of %dx%d at 12 fps" % (video, n, w, h + 1) in r.stdout
    pictures = pngs(out)
    assert len(pictures) == n
    assert {p.shape for p in pictures} == {(h, w, 3)}  # the PNGs share the one crop
    probe = ffprobe(video)
    assert probe["codec_name"] == "h264" and probe["pix_fmt"] == "yuv420p"
    assert int(probe["nb_read_frames"]) == n
    assert (int(probe["width"]), int(probe["height"])) == (w, h + 1)
    assert probe["r_frame_rate"] == "12/1"
    frames = decode(video, w, h + 1)
    assert len(frames) == n
    m = matches(frames, pictures)
    assert [k for k, _ in m] == list(range(n)), m
    # H.264 at crf 18 with half-resolution colour (yuv420p): about 2.5 grey
    # levels from its own picture, 12 and more from any other frame
    assert max(d for _, d in m) < 5, m
    # the added row is the dark gap colour (32, 32, 32)
    assert np.abs(frames[:, -1] - 32).mean() < 4
    assert leftovers(tmp_path) == ["v.mp4"]  # no partial file beside it


def gif_frames(path):
    g = Image.open(path)
    frames, durations = [], []
    for i in range(g.n_frames):
        g.seek(i)
        durations.append(g.info["duration"])
        frames.append(np.asarray(g.convert("RGB"), dtype=float))
    return g, frames, durations


def gif_or_skip(r):
    if "built without giflib" in r.stderr:
        pytest.skip("this httrack was built without giflib (libgif-dev)")


def test_gif_reads_back_with_pil_frame_for_frame(cli, seq, tmp_path):
    (w, h), _ = union_size(seq, range(FRAMES))
    out, video = tmp_path / "pics", tmp_path / "v.gif"
    r = run(cli, seq, seq, "-o", out, "-q", "--video", video, "--fps", "30")
    gif_or_skip(r)
    assert r.returncode == 0, r.stderr
    assert "video: %s, %d frames of %dx%d at 30 fps" % (video, FRAMES, w, h) in r.stdout
    pictures = pngs(out)
    g, frames, durations = gif_frames(video)
    assert g.n_frames == FRAMES and g.size == (w, h)
    assert g.info.get("loop") == 0  # for ever
    # whole hundredths that add up to the true length: 1/30 s is 3 or 4
    assert set(durations) <= {30, 40} and sum(durations) == round(FRAMES * 1000 / 30, -1)
    m = matches(frames, pictures)
    assert [k for k, _ in m] == list(range(FRAMES)), m
    assert max(d for _, d in m) < 1.5, m  # 256 colours a frame are plenty here
    # flat colours stay exact: the outline's magenta is in every frame
    for f, p in zip(frames, pictures):
        magenta = np.all(p == (255, 0, 255), axis=-1)
        assert magenta.sum() > 100 and np.all(f[magenta] == (255, 0, 255))
    assert leftovers(tmp_path) == ["v.gif"]


def test_a_skipped_frame_is_left_out_and_the_order_kept(cli, seq, tmp_path):
    part = tmp_path / "seq"
    shutil.copytree(seq, part)
    (part / "depth" / "000003.png").unlink()
    order = [5, 3, 1, 6, 2]
    kept = [5, 1, 6, 2]
    (w, h), _ = union_size(seq, kept)  # frame 3 has no say in the crop
    out, video = tmp_path / "pics", tmp_path / "v.gif"
    r = run(cli, part, seq, "-o", out, "-q", "--video", video,
            "--frames", ",".join(map(str, order)))
    gif_or_skip(r)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("frame 3 skipped") == 1 and "000003.png" in r.stderr
    assert "overlay: 4 pictures in %s, 1 frame skipped" % out in r.stdout
    g, frames, durations = gif_frames(video)
    assert g.n_frames == 4 and g.size == (w, h)
    assert durations == [100] * 4  # the default 10 fps
    names = sorted(out.glob("*.png"))
    assert [int(p.stem) for p in names] == sorted(kept)
    m = matches(frames, pngs(out))
    assert [sorted(kept)[k] for k, _ in m] == kept, m


@needs_ffmpeg
def test_without_ffmpeg_the_pngs_are_written_and_the_exit_is_1(cli, seq, tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = dict(os.environ, PATH=str(empty))
    out, video = tmp_path / "pics", tmp_path / "v.mp4"
    r = run(cli, seq, seq, "-o", out, "-q", "--frames", "0:3", "--video", video, env=env)
    assert r.returncode == 1
    assert "cannot make the video %s: ffmpeg is not on PATH" % video in r.stderr
    assert "apt-get install ffmpeg" in r.stderr
    assert "the PNGs are written all the same" in r.stderr
    assert "overlay: 3 pictures in" in r.stdout
    assert leftovers(out) == ["000000.png", "000001.png", "000002.png"]
    assert leftovers(tmp_path) == []  # neither the video nor a partial one


@needs_ffmpeg
@pytest.mark.parametrize("script, says", [
    # reads everything, then fails as an encoder would
    ('cat >/dev/null; echo "Error: fake encoder broke" >&2; exit 3',
     "ffmpeg failed (exit status 3): Error: fake encoder broke"),
    # stops reading early and claims success
    ('head -c 10 >/dev/null; echo "gave up" >&2; exit 0',
     "ffmpeg failed (it stopped reading after 0 frames): gave up"),
])
def test_a_failing_ffmpeg_is_an_error_with_its_last_lines(cli, seq, tmp_path, script, says):
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "ffmpeg").write_text("#!/bin/sh\n" + script + "\n")
    (fake / "ffmpeg").chmod(0o755)
    env = dict(os.environ, PATH="%s:%s" % (fake, os.environ["PATH"]))
    out, video = tmp_path / "pics", tmp_path / "v.mp4"
    r = run(cli, seq, seq, "-o", out, "-q", "--frames", "0:3", "--video", video, env=env)
    assert r.returncode == 1
    assert says in r.stderr, r.stderr
    assert len(leftovers(out)) == 3
    assert leftovers(tmp_path) == []


@needs_ffmpeg
def test_the_real_ffmpeg_refusing_a_format_leaves_no_file(cli, seq, tmp_path):
    out, video = tmp_path / "pics", tmp_path / "v.nosuchformat"
    r = run(cli, seq, seq, "-o", out, "-q", "--frames", "0:2", "--video", video)
    assert r.returncode == 1
    assert "ffmpeg failed (exit status" in r.stderr
    assert "Unable to find a suitable output format" in r.stderr, r.stderr
    assert len(leftovers(out)) == 2 and leftovers(tmp_path) == []


def test_video_options_misuse(cli, seq, tmp_path):
    out = tmp_path / "pics"
    for bad in (["--video", tmp_path / "v.mp4", "--fps", "0"],
                ["--video", tmp_path / "v.mp4", "--fps", "x"],
                ["--video", tmp_path / "v.mp4", "--fps", "121"],
                ["--video", tmp_path / "v.gif", "--fps", "60"],
                ["--video", tmp_path / "noextension"],
                ["--video", tmp_path / ".mp4"],
                ["--fps", "5"]):
        r = run(cli, seq, seq, "-o", out, *bad)
        assert r.returncode == 2, (bad, r.stderr)
        assert r.stderr.startswith("httrack overlay: ") and "--help" in r.stderr, bad
    assert not out.exists() and leftovers(tmp_path) == []
