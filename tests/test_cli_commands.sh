#!/usr/bin/env bash
# Every httrack subcommand's exit codes (0 success, 1 failure, 2 misuse:
# `httrack --help`) and the shape of what each writes or prints:
#   - every command: --help exits 0 on stdout, with an Example section that
#     runs the command; an unknown option exits 2
#     with the two lines "httrack CMD: unknown option ..." / "Try ...";
#   - a failure (a file that is not there, a folder that cannot be made, a
#     device that does not exist) exits 1 with one line naming it;
#   - render: a 16-bit grey PNG of the camera's size and a PLY whose vertex
#     count is the printed hand pixels, its size 12 bytes a vertex;
#   - volume: a float32 .npy whose shape is the JSON's, its size exact;
#   - info: the version line and the selected device;
#   - eval: eval.json's keys, the CSV headers (frame, the 20 angles, mean;
#     frame, the 21 keypoints, mean, max), one row a frame;
#   - bench edt and bench mds: their JSON's keys; bench cost --loop's.
# usage: test_cli_commands.sh HTTRACK
set -euo pipefail
httrack=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$httrack" synth -q -o "$tmp/seq" --frames 2 >/dev/null

# --help and misuse, every command
for c in synth render track calibrate eval overlay volume info "bench edt" "bench mds" \
         "bench cost"; do
    # shellcheck disable=SC2086
    "$httrack" $c --help >"$tmp/out" 2>"$tmp/err" || fail "$c --help: exit $?"
    grep -q "^usage: httrack $c" "$tmp/out" && [ ! -s "$tmp/err" ] || fail "$c --help: $(head -1 "$tmp/out")"
    # --help teaches: an Example section whose first line runs this command
    awk -v c="  httrack $c" '/^Examples?[ :,]/ { ex = 1; next }
        ex && index($0, c) == 1 { ok = 1 } ex && /^$/ { ex = 0 } END { exit !ok }' "$tmp/out" ||
        fail "$c --help: no Example section with a '  httrack $c' line"
    set +e
    # shellcheck disable=SC2086
    "$httrack" $c --bogus >"$tmp/out" 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 2 ] || fail "$c --bogus: exit $rc, want 2"
    [ "$(wc -l < "$tmp/err")" = 2 ] && grep -q "^httrack $c: unknown .*--bogus" "$tmp/err" &&
        grep -q "^Try 'httrack $c --help'.$" "$tmp/err" && [ ! -s "$tmp/out" ] ||
        fail "$c --bogus: $(cat "$tmp/err")"
done
"$httrack" --help >"$tmp/out" || fail "httrack --help: exit $?"
grep -A1 "^Example:" "$tmp/out" | grep -q "^  httrack " || fail "httrack --help: no Example"
set +e
"$httrack" frobnicate >/dev/null 2>"$tmp/err"; rc=$?
set -e
[ "$rc" = 2 ] && grep -q "frobnicate" "$tmp/err" || fail "an unknown command: exit $rc"

# failures: exit 1, one line naming what failed
mkdir -p "$tmp/empty"
expect_failure() { # what it must name, command...
    local what=$1; shift
    set +e
    "$httrack" "$@" >/dev/null 2>"$tmp/err"
    local rc=$?
    set -e
    [ "$rc" = 1 ] && [ "$(wc -l < "$tmp/err")" = 1 ] && grep -q -- "$what" "$tmp/err" ||
        fail "$*: exit $rc (want 1), $(cat "$tmp/err")"
}
expect_failure "/dev/null/x" synth -q -o /dev/null/x --frames 1
expect_failure "$tmp/no/r.png" render -o "$tmp/no/r.png"
expect_failure "camera.json" track -q "$tmp/empty" -o "$tmp/r0"
expect_failure "camera.json" calibrate -q "$tmp/empty" -o "$tmp/s.json"
expect_failure "$tmp/nores/poses.csv" eval "$tmp/nores" "$tmp/seq"
expect_failure "$tmp/nores/poses.csv" overlay "$tmp/seq" "$tmp/nores" -o "$tmp/ov"
expect_failure "$tmp/no.png" volume "$tmp/no.png" -o "$tmp/v.npy"
expect_failure "nosuchdevice" info --device nosuchdevice
expect_failure "nosuchdevice" bench edt --device nosuchdevice --repeat 1
expect_failure "camera.json" bench cost --seq "$tmp/empty"
set +e
"$httrack" bench cost --loop 0 >/dev/null 2>"$tmp/err"; rc=$?
set -e
[ "$rc" = 2 ] && grep -q -- "--loop wants a positive integer, not '0'" "$tmp/err" ||
    fail "bench cost --loop 0: exit $rc, $(cat "$tmp/err")"

# render: the PNG's header and the PLY's vertices
"$httrack" render -o "$tmp/r.png" --ply "$tmp/r.ply" >"$tmp/out"
px=$(sed -n 's/.*, \([0-9]*\) hand pixels.*/\1/p' "$tmp/out")
[ -n "$px" ] && [ "$px" -gt 1000 ] || fail "render: $(cat "$tmp/out")"
python3 - "$tmp/r.png" "$tmp/r.ply" "$px" <<'PY' || fail "render: the files' shapes"
import struct, sys
png, ply, px = open(sys.argv[1], "rb").read(), open(sys.argv[2], "rb").read(), int(sys.argv[3])
w, h, depth, colour = struct.unpack(">IIBB", png[16:26])
assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[12:16] == b"IHDR", png[:16]
assert (w, h, depth, colour) == (320, 240, 16, 0), (w, h, depth, colour)
head, body = ply.split(b"end_header\n", 1)
n = int(head.split(b"element vertex ")[1].split(b"\n")[0])
assert n == px and len(body) == 12 * n, (n, px, len(body))
assert b"format binary_little_endian 1.0" in head
PY

# volume: the .npy's header against the JSON beside it
"$httrack" volume "$tmp/seq/depth/000000.png" -o "$tmp/v.npy" >/dev/null
python3 - "$tmp/v.npy" "$tmp/v.json" <<'PY' || fail "volume: the files' shapes"
import ast, json, sys
raw, meta = open(sys.argv[1], "rb").read(), json.load(open(sys.argv[2]))
for key in ("origin_mm", "voxel_mm", "shape", "order", "margin_mm", "points", "backend", "device"):
    assert key in meta, key
assert raw[:6] == b"\x93NUMPY"
hlen = int.from_bytes(raw[8:10], "little")
head = ast.literal_eval(raw[10:10 + hlen].decode("latin1"))
assert head["descr"] == "<f4" and not head["fortran_order"], head
assert list(head["shape"]) == meta["shape"] and meta["order"] == "zyx", (head, meta)
nz, ny, nx = meta["shape"]
assert len(raw) == 10 + hlen + 4 * nz * ny * nx
assert meta["voxel_mm"] == 2 and meta["points"] > 1000
PY

# info: the version and the device it would use
"$httrack" info >"$tmp/out"
head -1 "$tmp/out" | grep -Eq '^httrack [0-9]+\.[0-9]+\.[0-9]+ \(libhandtrack [0-9.]+\)$' &&
    grep -q "^selected: " "$tmp/out" || fail "info: $(cat "$tmp/out")"

# eval: its JSON and its two CSVs, one row a frame
"$httrack" track -q "$tmp/seq" -o "$tmp/run" >/dev/null
"$httrack" eval "$tmp/run" "$tmp/seq" --json >"$tmp/eval.json"
python3 - "$tmp/eval.json" "$tmp/run" <<'PY' || fail "eval: the output's shape"
import csv, json, sys
j = json.load(open(sys.argv[1]))
assert set(j) == {"summary", "frames"}, set(j)
s = j["summary"]
for key in ("frames", "first_frame", "frames_not_tracked", "middle_pip_error_rad",
            "finger_angle_error_rad", "keypoint_error_mean_mm", "keypoint_error_max_mm",
            "frames_with_max_keypoint_error_under"):
    assert key in s, key
assert s["frames"] == 2 and len(j["frames"]) == 2
assert json.load(open(sys.argv[2] + "/eval.json")) == j
a = list(csv.reader(open(sys.argv[2] + "/eval_angles.csv")))
k = list(csv.reader(open(sys.argv[2] + "/eval_keypoints.csv")))
assert a[0][0] == "frame" and a[0][1] == "thumb_cmc_flex" and a[0][-1] == "mean" and len(a[0]) == 22
assert k[0][0] == "frame" and k[0][1] == "wrist" and k[0][-2:] == ["mean", "max"] and len(k[0]) == 24
assert len(a) == 3 and len(k) == 3 and all(len(r) == len(a[0]) for r in a)
PY

# bench edt and bench mds: their JSON
"$httrack" bench edt --json --repeat 1 >"$tmp/edt.json"
"$httrack" bench mds --json --budget 20 >"$tmp/mds.json"
"$httrack" bench cost --seq "$tmp/seq" --frame 1 --finger-step --batch 6 --loop 2 --json \
    >"$tmp/loop.json"
python3 - "$tmp/edt.json" "$tmp/mds.json" <<'PY' || fail "bench edt|mds: the JSON's shape"
import json, sys
e, m = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
assert e["bench"] == "edt" and e["repeat"] == 1 and e["points"] > 1000
assert [r["voxel_mm"] for r in e["results"]] == [2, 1]
for r in e["results"]:
    for key in ("shape", "voxels", "opencl_ms", "opencl_host_voxelize_ms",
                "opencl_envelope_ms", "c_ms", "max_diff_mm", "envelope_max_diff_mm"):
        assert key in r, key
    assert r["voxels"] == r["shape"][0] * r["shape"][1] * r["shape"][2]
    assert r["max_diff_mm"] == 0  # OpenCL and the C reference agree exactly
    assert r["envelope_max_diff_mm"] == 0  # and so do both line kernels
assert m["bench"] == "mds" and m["budget_per_simplex"] == 20 and len(m["problems"]) > 5
for p in m["problems"]:
    assert set(p["modes"]) == {"sequential", "speculative"}, p["name"]
    assert p["budget"] == 20 * (p["n"] + 1), p["name"]
PY
python3 - "$tmp/loop.json" <<'PY' || fail "bench cost --loop: the JSON's shape"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["batch"] == 6 and j["rounds"] == 2 and j["calls_a_round"] == 10, j
assert j["finger_step"] is True and j["as_differences"] is True, j
t, r = j["per_eval_s"], j["gl_over_scored"]
assert 0 < t["scored_fastest"] <= t["scored_median"], t
assert 0 < t["gl_render_fd_fastest"] <= t["gl_render_fd_median"], t
# each ratio is its two times' (printed to 4 digits)
assert abs(r["fastest"] - t["gl_render_fd_fastest"] / t["scored_fastest"]) <= 2e-3 * r["fastest"]
assert abs(r["median"] - t["gl_render_fd_median"] / t["scored_median"]) <= 2e-3 * r["median"]
PY
echo "test_cli_commands: every subcommand's exit codes 0, 1, 2 and output shapes"
