#!/usr/bin/env bash
# httrack track's result folder loses nothing and overwrites nothing:
#  1. -o the sequence itself, or a folder inside it, is refused (exit 2) and
#     the ground truth is untouched;
#  2. a folder that holds results is refused without --force; --force
#     removes the old results and eval's stale files;
#  3. SIGINT, SIGTERM and SIGKILL at a random moment leave the three files
#     with the same frames and no temporary file; SIGINT/SIGTERM exit
#     130/143 and say how many frames were kept; --resume then gives the
#     same poses and keypoints, bit for bit, as a run never stopped; a
#     signal while the sequence opens says nothing was written;
#     each row is one write() a file, synced every 64 frames or 5 s (strace);
#  4. --resume with other options, or without run.json, is refused;
#  5. a full disk (a 200 kB tmpfs; root only, else that part is skipped)
#     exits 1 naming the file and "No space left on device", with the three
#     files holding the same frames;
#  6. one stray depth/000999.png beside 6 frames gives one line about the
#     993 missing frames, not one line each, and a row for every frame;
#     --frames 0:6 leaves it out; --frames 8:16 writes rows for frames 8..15
#     that eval and overlay read as those frames, resumes bit for bit, and
#     bad ranges are refused;
#  7. eval refuses results that do not cover the ground truth (unless
#     --partial) and counts the frames that were not tracked apart;
#  8. synth -n 10 over a 24-frame sequence is refused, and with --force
#     leaves exactly the 10 new frames;
#  9. a bad option gives one line, and a folder that cannot be made says why;
# 10. a named OpenCL device that is not there, a voxel size no hand fits,
#     and --renderer opencl without an OpenCL platform are one error before
#     frame 0, with no output folder made; --backend auto without one warns
#     in one line; the progress bar shows on a terminal only, not with -q.
#   test_cli_results.sh HTTRACK
set -euo pipefail
httrack=$1
tmp=$(mktemp -d)
cleanup() { mountpoint -q "$tmp/full-disk" 2>/dev/null && umount "$tmp/full-disk"; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
fast=(--backend c --alternations 1 --max-evals-palm 60 --max-evals-fingers 120)
rows() { echo $(($(wc -l < "$1") - 1)); }
same_rows() { # folder: the three files hold the same frames 0..n-1
    local n; n=$(rows "$1/poses.csv")
    for f in keypoints.csv stats.csv; do
        [ "$(rows "$1/$f")" = "$n" ] || fail "$1: poses.csv has $n rows, $f $(rows "$1/$f")"
        [ "$(tail -n +2 "$1/$f" | cut -d, -f1 | tr '\n' ' ')" = \
          "$(tail -n +2 "$1/poses.csv" | cut -d, -f1 | tr '\n' ' ')" ] || fail "$1/$f: other frames"
    done
    [ -z "$(find "$1" -name '.*.tmp-*')" ] || fail "$1: temporary files left: $(ls -a "$1")"
    echo "$n"
}

"$httrack" synth -q -o "$tmp/seq" -n 24 >/dev/null
cp "$tmp/seq/poses.csv" "$tmp/gt_poses.csv"
cp "$tmp/seq/keypoints.csv" "$tmp/gt_keypoints.csv"

# 1. the sequence's own folder, or one inside it
for o in "$tmp/seq" "$tmp/seq/out" "$tmp/seq/./depth/.."; do
    set +e
    "$httrack" track "$tmp/seq" -o "$o" -q "${fast[@]}" 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 2 ] || fail "-o $o: exit $rc, want 2"
    grep -q "ground truth" "$tmp/err" || fail "-o $o: $(cat "$tmp/err")"
done
cmp -s "$tmp/seq/poses.csv" "$tmp/gt_poses.csv" || fail "the ground truth poses.csv changed"
cmp -s "$tmp/seq/keypoints.csv" "$tmp/gt_keypoints.csv" || fail "keypoints.csv changed"
[ ! -e "$tmp/seq/out" ] || fail "$tmp/seq/out was created"

# the uninterrupted run, the reference for 3.
"$httrack" track "$tmp/seq" -o "$tmp/full" -q "${fast[@]}" >/dev/null
[ "$(same_rows "$tmp/full")" = 24 ] || fail "the full run does not hold 24 frames"
[ -f "$tmp/full/run.json" ] || fail "no run.json"

# 2. results are not replaced without --force
"$httrack" eval "$tmp/full" "$tmp/seq" >/dev/null
set +e
"$httrack" track "$tmp/seq" -o "$tmp/full" -q "${fast[@]}" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 2 ] || fail "a folder with results: exit $rc, want 2"
grep -q "already holds results" "$tmp/err" || fail "$(cat "$tmp/err")"
[ "$(rows "$tmp/full/poses.csv")" = 24 ] || fail "refused run changed poses.csv"
cp -r "$tmp/full" "$tmp/forced"
"$httrack" track "$tmp/seq" -o "$tmp/forced" -q --force --frames 5 "${fast[@]}" >/dev/null \
    2>"$tmp/err"
grep -q "removed .*eval.json" "$tmp/err" || fail "--force did not say what it removed"
[ "$(same_rows "$tmp/forced")" = 5 ] || fail "--force --frames 5 did not leave 5 frames"
for f in eval.json eval_angles.csv eval_keypoints.csv; do
    [ ! -e "$tmp/forced/$f" ] || fail "--force left the stale $f"
done

# 3. interrupts at a random moment, then --resume
for sig in INT TERM KILL; do
    part="$tmp/part-$sig"
    "$httrack" track "$tmp/seq" -o "$part" -q "${fast[@]}" >/dev/null 2>"$tmp/err-$sig" &
    pid=$!
    # a random moment after a random number of frames (1..16 of 24), so that
    # the stop lands inside the run however loaded the machine (3a stops
    # one before frame 0)
    k=$((RANDOM % 16 + 1))
    for _ in $(seq 600); do
        [ -f "$part/poses.csv" ] && [ "$(rows "$part/poses.csv")" -ge "$k" ] && break
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.05
    done
    sleep "$(awk -v s="$RANDOM" 'BEGIN { srand(s); printf "%.2f", 0.2 * rand() }')"
    kill -s "$sig" "$pid" 2>/dev/null || true
    set +e
    wait "$pid"
    rc=$?
    set -e
    case "$sig" in
    INT) want=130 ;;
    TERM) want=143 ;;
    KILL) want=137 ;;
    esac
    if [ ! -f "$part/poses.csv" ]; then # stopped before frame 0 (a loaded machine)
        [ "$rc" = "$want" ] || fail "SIG$sig before frame 0: exit $rc, want $want"
        [ "$sig" = KILL ] || grep -qE "stopped before frame 0; nothing written to $part|: 0 frames kept in $part" \
            "$tmp/err-$sig" || fail "SIG$sig before frame 0: $(cat "$tmp/err-$sig")"
        echo "SIG$sig: stopped before frame 0" >&2
        "$httrack" track "$tmp/seq" -o "$part" -q --resume "${fast[@]}" >/dev/null 2>"$tmp/err"
        grep -q "holds no results; starting from frame 0" "$tmp/err" ||
            fail "resume after a stop before frame 0: $(cat "$tmp/err")"
        cmp -s "$part/poses.csv" "$tmp/full/poses.csv" || fail "SIG$sig: poses differ"
        continue
    fi
    kept=$(same_rows "$part")
    if [ "$kept" = 24 ] && [ "$rc" = 0 ]; then
        echo "note: the run ended before SIG$sig" >&2
    else
        [ "$rc" = "$want" ] || fail "SIG$sig: exit $rc, want $want"
        if [ "$sig" != KILL ]; then
            grep -q ": $kept frames\? kept in $part" "$tmp/err-$sig" ||
                fail "SIG$sig: no 'N frames kept' line: $(cat "$tmp/err-$sig")"
        fi
    fi
    echo "SIG$sig: $kept frames kept" >&2
    "$httrack" track "$tmp/seq" -o "$part" -q --resume "${fast[@]}" >/dev/null 2>"$tmp/err"
    grep -q "$kept of 24 frames were done" "$tmp/err" || fail "resume: $(cat "$tmp/err")"
    [ "$(same_rows "$part")" = 24 ] || fail "SIG$sig: the resumed run does not hold 24 frames"
    cmp -s "$part/poses.csv" "$tmp/full/poses.csv" ||
        fail "SIG$sig: resumed poses differ from the uninterrupted run's"
    cmp -s "$part/keypoints.csv" "$tmp/full/keypoints.csv" ||
        fail "SIG$sig: resumed keypoints differ"
done

# a run killed between two of its files' writes: --resume cuts back
cp -r "$tmp/full" "$tmp/cut"
head -n 11 "$tmp/full/poses.csv" > "$tmp/cut/poses.csv"   # 10 frames
head -n 10 "$tmp/full/stats.csv" > "$tmp/cut/stats.csv"   # 9 frames
"$httrack" track "$tmp/seq" -o "$tmp/cut" -q --resume "${fast[@]}" >/dev/null 2>"$tmp/err"
grep -q "cut from 10 to 9 rows" "$tmp/err" || fail "no cut-back message: $(cat "$tmp/err")"
cmp -s "$tmp/cut/poses.csv" "$tmp/full/poses.csv" || fail "cut-back resume: poses differ"

# 3a. a signal before frame 0, while the sequence opens (its camera.json a
# FIFO that nobody writes, so that the open blocks): the message, the exit
# status, and no output folder
mkdir -p "$tmp/fifo-seq"
cp -r "$tmp/seq/depth" "$tmp/seq/poses.csv" "$tmp/fifo-seq/"
mkfifo "$tmp/fifo-seq/camera.json"
for sig in INT TERM; do
    "$httrack" track "$tmp/fifo-seq" -o "$tmp/fifo-out" -q 2>"$tmp/err" &
    pid=$!
    for _ in $(seq 100); do # until it waits in the FIFO's open (or 10 s)
        [ "$(cat "/proc/$pid/wchan" 2>/dev/null)" = wait_for_partner ] && break
        sleep 0.1
    done
    kill -"$sig" "$pid"
    for _ in $(seq 100); do # a signal it does not act on would leave it blocked
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    kill -0 "$pid" 2>/dev/null && { kill -KILL "$pid"; fail "SIG$sig while the sequence opens: ignored"; }
    set +e
    wait "$pid"
    rc=$?
    set -e
    [ "$sig" = INT ] && want=130 || want=143
    [ "$rc" = "$want" ] && [ "$(wc -l < "$tmp/err")" = 1 ] &&
        grep -q "(SIG$sig): stopped before frame 0; nothing written to $tmp/fifo-out$" "$tmp/err" &&
        [ ! -e "$tmp/fifo-out" ] || fail "SIG$sig while the sequence opens: exit $rc: $(cat "$tmp/err")"
done

# 3b. each frame's row is one write() to each file, and the three files are
# synced every 64 frames or 5 s (and once at the start and the end): strace
# on 130 frames with no hand in them (fast: each fails at once)
if strace -o /dev/null true 2>/dev/null; then
    "$httrack" synth -q -o "$tmp/nohand" -n 130 >/dev/null
    python3 - "$tmp/nohand/depth" <<'PY'
import os, struct, sys, zlib
def chunk(t, d):
    return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d))
png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 320, 240, 16, 0, 0, 0, 0))
       + chunk(b"IDAT", zlib.compress(b"\0" * (241 * 640))) + chunk(b"IEND", b""))
for f in os.listdir(sys.argv[1]):
    open(os.path.join(sys.argv[1], f), "wb").write(png)
PY
    # LeakSanitizer cannot run under ptrace: the sanitized suite's leak check
    # is off for this one traced run (every other run here keeps it)
    ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0" \
    strace -f -ttt -y -e trace=write,fdatasync,fsync -o "$tmp/strace.txt" \
        "$httrack" track "$tmp/nohand" -o "$tmp/nohand-out" -q >/dev/null
    python3 - "$tmp/strace.txt" "$tmp/nohand-out" <<'PY' || fail "writes and syncs of the three files"
import re, sys
log, out = sys.argv[1], sys.argv[2]
for name in ("poses.csv", "keypoints.csv", "stats.csv"):
    path = "%s/%s>" % (out, name)
    writes, syncs = 0, []  # syncs: (rows written before it, time)
    for line in open(log):
        m = re.match(r"\d+ +([\d.]+) (\w+)\(\d+<(.*?)>", line)
        if not m or m.group(3) + ">" != path:
            continue
        if m.group(2) == "write":
            writes += 1
        elif m.group(2) in ("fdatasync", "fsync"):
            syncs.append((writes - 1, float(m.group(1))))
    assert writes == 131, "%s: %d write() calls for a header and 130 rows" % (name, writes)
    assert syncs and syncs[0][0] == 0 and syncs[-1][0] == 130, (name, syncs)
    for (r0, t0), (r1, t1) in zip(syncs, syncs[1:-1]):
        assert r1 - r0 == 64 or t1 - t0 >= 4.9, "%s: synced after %d rows, %.1f s" % (
            name, r1 - r0, t1 - t0)
    assert 64 in [r for r, _ in syncs] or syncs[1][1] - syncs[0][1] >= 4.9, (name, syncs)
print("one write() a row; synced after rows %s" % [r for r, _ in syncs])
PY
else
    echo "note: strace cannot trace here: the write()/sync part is skipped" >&2
fi

# 4. --resume refuses another run's results
set +e
"$httrack" track "$tmp/seq" -o "$tmp/full" -q --resume --fd-weight 0.5 "${fast[@]}" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "made from another run: options differ" "$tmp/err" ||
    fail "resume with other options: exit $rc: $(cat "$tmp/err")"
set +e # the contraction changes the poses, so run.json holds it too
"$httrack" track "$tmp/seq" -o "$tmp/full" -q --resume --contraction 0.25 "${fast[@]}" \
    2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "made from another run: options differ" "$tmp/err" ||
    fail "resume with another --contraction: exit $rc: $(cat "$tmp/err")"
rm "$tmp/forced/run.json"
set +e
"$httrack" track "$tmp/seq" -o "$tmp/forced" -q --resume "${fast[@]}" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "run.json is missing" "$tmp/err" || fail "resume without run.json: $rc"

# 5. a full disk
mkdir "$tmp/full-disk"
if [ "$(id -u)" = 0 ] && mount -t tmpfs -o size=200k tmpfs "$tmp/full-disk" 2>/dev/null; then
    "$httrack" synth -q -o "$tmp/long" -n 200 >/dev/null
    set +e
    "$httrack" track "$tmp/long" -o "$tmp/full-disk/out" -q --backend c --alternations 1 \
        --max-evals-palm 8 --max-evals-fingers 22 >/dev/null 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 1 ] || fail "full disk: exit $rc, want 1"
    grep -q "cannot write $tmp/full-disk/out/[a-z]*\.csv: No space left on device" "$tmp/err" ||
        fail "full disk message: $(cat "$tmp/err")"
    kept=$(same_rows "$tmp/full-disk/out")
    [ "$kept" -gt 0 ] && [ "$kept" -lt 200 ] || fail "full disk: $kept frames kept"
    echo "full disk: $kept frames kept, alike in the three files" >&2
    umount "$tmp/full-disk"
else
    echo "note: not root or no tmpfs mount: the full-disk part is skipped" >&2
fi

# 6. one stray frame file
"$httrack" synth -q -o "$tmp/stray" -n 6 >/dev/null
cp "$tmp/stray/depth/000005.png" "$tmp/stray/depth/000999.png"
"$httrack" track "$tmp/stray" -o "$tmp/stray-out" -q "${fast[@]}" >/dev/null 2>"$tmp/err" || true
grep -q "993 of the 1000 frames have no depth file in .* (000006.png to 000998.png)" "$tmp/err" ||
    fail "no summary of the missing frames: $(head -c 300 "$tmp/err")"
[ "$(wc -l < "$tmp/err")" -le 3 ] || fail "$(wc -l < "$tmp/err") lines on stderr, want a summary"
[ "$(same_rows "$tmp/stray-out")" = 1000 ] || fail "not a row for each of the 1000 frames"

# 6b. --frames A:B: the stray file left out, and a range of a sequence
"$httrack" track "$tmp/stray" -o "$tmp/stray-06" -q --frames 0:6 "${fast[@]}" >/dev/null \
    2>"$tmp/err"
[ ! -s "$tmp/err" ] || fail "--frames 0:6 still reports missing frames: $(cat "$tmp/err")"
[ "$(same_rows "$tmp/stray-06")" = 6 ] || fail "--frames 0:6: not 6 rows"
"$httrack" track "$tmp/seq" -o "$tmp/range" -q --frames 8:16 "${fast[@]}" >"$tmp/out"
grep -q "^track: 8 frames (8 to 15)" "$tmp/out" || fail "--frames 8:16 summary: $(cat "$tmp/out")"
[ "$(same_rows "$tmp/range")" = 8 ] || fail "--frames 8:16: not 8 rows"
[ "$(tail -n +2 "$tmp/range/poses.csv" | cut -d, -f1 | tr '\n' ' ')" = "8 9 10 11 12 13 14 15 " ] ||
    fail "--frames 8:16: the rows are not frames 8..15"
grep -q '"first_frame":[[:space:]]*8,' "$tmp/range/run.json" || fail "run.json has no first_frame 8"
# the open forms: A: runs to the end, :B is the first B frames
"$httrack" track "$tmp/seq" -o "$tmp/range-open" -q --frames 21: "${fast[@]}" >/dev/null
[ "$(tail -n +2 "$tmp/range-open/poses.csv" | cut -d, -f1 | tr '\n' ' ')" = "21 22 23 " ] ||
    fail "--frames 21: are not frames 21..23"
"$httrack" track "$tmp/seq" -o "$tmp/range-first" -q --frames :2 "${fast[@]}" >/dev/null
[ "$(tail -n +2 "$tmp/range-first/poses.csv" | cut -d, -f1 | tr '\n' ' ')" = "0 1 " ] ||
    fail "--frames :2 are not frames 0 and 1"
"$httrack" eval "$tmp/range" "$tmp/seq" >"$tmp/out"
grep -q "^eval: 8 frames (8 to 15)" "$tmp/out" || fail "eval of frames 8..15: $(cat "$tmp/out")"
[ "$(tail -n +2 "$tmp/range/eval_angles.csv" | cut -d, -f1 | head -1)" = 8 ] ||
    fail "eval_angles.csv does not start at frame 8"
# eval scores frame 8 against the truth of frame 8: the range's errors are
# the full run's size, not those of a pose compared with another frame's
python3 - "$tmp/range/eval.json" <<'PY' || fail "eval of the range: errors too large"
import json, sys
s = json.load(open(sys.argv[1]))["summary"]
sys.exit(0 if s["first_frame"] == 8 and s["keypoint_error_mean_mm"] < 5 else 1)
PY
# a range resumed after a cut is the uninterrupted range, bit for bit
cp -r "$tmp/range" "$tmp/range-cut"
for f in poses.csv keypoints.csv stats.csv; do
    head -n 4 "$tmp/range/$f" > "$tmp/range-cut/$f"   # frames 8, 9, 10
done
"$httrack" track "$tmp/seq" -o "$tmp/range-cut" -q --frames 8:16 --resume "${fast[@]}" \
    >/dev/null 2>"$tmp/err"
grep -q "3 of 8 frames were done; going on from frame 11" "$tmp/err" ||
    fail "range resume: $(cat "$tmp/err")"
cmp -s "$tmp/range-cut/poses.csv" "$tmp/range/poses.csv" || fail "range resume: poses differ"
set +e
"$httrack" track "$tmp/seq" -o "$tmp/range-cut" -q --frames 9:16 --resume "${fast[@]}" \
    2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "first_frame" "$tmp/err" || fail "resume with other --frames: $rc"
for bad in 30: 5:3 0 -1:4 x:4 3:x; do
    set +e
    "$httrack" track "$tmp/seq" -o "$tmp/bad-range" -q --frames "$bad" 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 2 ] && [ ! -e "$tmp/bad-range" ] || fail "--frames $bad: exit $rc: $(cat "$tmp/err")"
done
# the strict readers name a range file's first frame
set +e
"$httrack" render -o "$tmp/r.png" --pose "$tmp/range/poses.csv" 2>"$tmp/err"
set -e
grep -q "frame is 8, expected 0.*read_frames" "$tmp/err" || fail "render: $(cat "$tmp/err")"
"$httrack" overlay "$tmp/seq" "$tmp/range" -o "$tmp/range-pics" -q --frames 6:9 >"$tmp/out" \
    2>"$tmp/err"
grep -q "frames 6 to 7 skipped: the result starts at frame 8" "$tmp/err" &&
    [ -f "$tmp/range-pics/000008.png" ] || fail "overlay of a range: $(cat "$tmp/err" "$tmp/out")"

# 7. eval: results that do not cover the ground truth, and untracked frames
cp -r "$tmp/full" "$tmp/short"
head -n 11 "$tmp/full/keypoints.csv" > "$tmp/short/keypoints.csv"
set +e
"$httrack" eval "$tmp/short" "$tmp/seq" >"$tmp/out" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "24 poses and 10 keypoint rows, the ground truth 24 and 24" "$tmp/err" ||
    fail "eval of mismatched files: exit $rc: $(cat "$tmp/err")"
"$httrack" eval "$tmp/short" "$tmp/seq" --partial >"$tmp/out" 2>"$tmp/err"
grep -q "^eval: 10 frames" "$tmp/out" && grep -q "warning" "$tmp/err" || fail "eval --partial"
set +e
"$httrack" eval "$tmp/forced" "$tmp/seq" >"$tmp/out" 2>"$tmp/err"   # 5 frames of 24
rc=$?
set -e
[ "$rc" = 1 ] || fail "eval of 5 frames against 24: exit $rc"
cp -r "$tmp/full" "$tmp/untracked"
sed -i '4s/,HT_OK,/,HT_ERR_NO_HAND,/; 7s/,HT_OK,/,HT_ERR_IO,/' "$tmp/untracked/stats.csv"
"$httrack" eval "$tmp/untracked" "$tmp/seq" >"$tmp/out"
grep -q "2 of the 24 frames were not tracked" "$tmp/out" || fail "eval: $(cat "$tmp/out")"
grep -q '"frames_not_tracked":	2' "$tmp/untracked/eval.json" || fail "eval.json: no count"
[ "$(grep -c '"tracked":	false' "$tmp/untracked/eval.json")" = 2 ] || fail "eval.json: flags"

# 8. synth over a longer sequence: refused, or with --force exactly the new one
set +e
"$httrack" synth -q -o "$tmp/seq" -n 10 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 2 ] && grep -q "is not empty: --force" "$tmp/err" || fail "synth over a sequence: $rc"
[ "$(ls "$tmp/seq/depth" | wc -l)" = 24 ] || fail "the refused synth changed depth/"
"$httrack" synth -q -o "$tmp/seq" -n 10 --force >/dev/null 2>"$tmp/err"
[ "$(ls "$tmp/seq/depth" | wc -l)" = 10 ] || fail "synth --force left $(ls "$tmp/seq/depth" | wc -l) frames"
[ "$(rows "$tmp/seq/poses.csv")" = 10 ] || fail "synth --force: poses.csv rows"

# 9. one line for a bad option, and the reason a folder cannot be made
for c in track overlay eval synth; do
    set +e
    "$httrack" "$c" --bogus 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 2 ] && [ "$(grep -c bogus "$tmp/err")" = 1 ] &&
        grep -q "unknown option '--bogus'" "$tmp/err" || fail "$c --bogus: $(cat "$tmp/err")"
done
touch "$tmp/a-file"
set +e
"$httrack" synth -q -o "$tmp/a-file/sub" 2>"$tmp/err"
set -e
grep -q "cannot create folder .*: Not a directory" "$tmp/err" || fail "mkdir: $(cat "$tmp/err")"

# 10. misuse that would fail every frame is one error before frame 0
for o in "--device 7:7" "--backend opencl --device 9:9" "--voxel 0.01"; do
    set +e
    # shellcheck disable=SC2086
    "$httrack" track "$tmp/seq" -o "$tmp/misuse" -q $o --alternations 1 2>"$tmp/err"
    rc=$?
    set -e
    [ "$rc" = 1 ] && [ "$(wc -l < "$tmp/err")" = 1 ] && [ ! -e "$tmp/misuse" ] ||
        fail "track $o: exit $rc, $(wc -l < "$tmp/err") lines: $(cat "$tmp/err")"
done
# the OpenCL renderer with no OpenCL platform: one error before frame 0
mkdir -p "$tmp/no-vendors"
set +e
OCL_ICD_VENDORS="$tmp/no-vendors" "$httrack" track "$tmp/seq" -o "$tmp/misuse" -q \
    --renderer opencl --backend c 2>"$tmp/err"
rc=$?
"$httrack" track "$tmp/seq" -o "$tmp/misuse" -q --renderer vulkan 2>"$tmp/err2"
rc2=$?
set -e
# the GL renderer of this build: osmesa, else egl (httrack info says)
gl=$("$httrack" info | sed -n 's/^renderers built: \([a-z]*\).*/\1/p')
[ "$gl" = osmesa ] || [ "$gl" = egl ] || fail "httrack info names no GL renderer: '$gl'"
[ "$rc" = 1 ] && [ "$(wc -l < "$tmp/err")" = 1 ] && grep -q "the renderer: .*pocl.*--renderer $gl needs no OpenCL" "$tmp/err" &&
    [ ! -e "$tmp/misuse" ] || fail "--renderer opencl without OpenCL: exit $rc: $(cat "$tmp/err")"
[ "$rc2" = 2 ] && grep -q "renderer is auto, opencl, osmesa or egl" "$tmp/err2" || fail "--renderer vulkan"
# the default renderer (auto): OpenCL's ray caster where the backend is
# OpenCL, OSMesa (else EGL) without an OpenCL platform; the summary line
# names it
"$httrack" track "$tmp/seq" -o "$tmp/auto-cl" -q --frames 1 >"$tmp/out-cl"
OCL_ICD_VENDORS="$tmp/no-vendors" "$httrack" track "$tmp/seq" -o "$tmp/auto-c" -q --frames 1 \
    >"$tmp/out-c" 2>"$tmp/err-c"
grep -q "; OpenCL: .*; renderer opencl$" "$tmp/out-cl" || fail "auto renderer: $(cat "$tmp/out-cl")"
grep -q "; C (no OpenCL.*; renderer $gl$" "$tmp/out-c" || fail "auto renderer, no OpenCL: $(cat "$tmp/out-c")"
# --backend auto without a platform warns (one line) that it falls back to C
[ "$(wc -l < "$tmp/err-c")" = 1 ] &&
    grep -q "^httrack track: warning: .*no OpenCL platform.*plain-C fallback$" "$tmp/err-c" ||
    fail "auto backend, no OpenCL: the warning: $(cat "$tmp/err-c")"
# and so does calibrate, which shares the warning (track_warn_fallbacks())
OCL_ICD_VENDORS="$tmp/no-vendors" "$httrack" calibrate "$tmp/seq" -o "$tmp/cal-c.json" -q \
    --frames 1 --params scale >/dev/null 2>"$tmp/err-cal" || fail "calibrate, no OpenCL: exit $?"
[ "$(wc -l < "$tmp/err-cal")" = 1 ] &&
    grep -q "^httrack calibrate: warning: .*no OpenCL platform.*plain-C fallback$" "$tmp/err-cal" ||
    fail "calibrate, no OpenCL: the warning: $(cat "$tmp/err-cal")"

# the progress bar: on standard error when it is a terminal (script(1) makes
# one), with frames a second; not when it is a file, nor with -q
script -qec "'$httrack' track '$tmp/seq' -o '$tmp/tty' --frames 2 ${fast[*]} >/dev/null" \
    "$tmp/tty.log" >/dev/null || fail "track on a terminal: exit $?"
grep -q "\] 2/2  [0-9.]* frames/s  cost " "$tmp/tty.log" || fail "no progress bar on a terminal: $(cat -v "$tmp/tty.log")"
script -qec "'$httrack' track '$tmp/seq' -o '$tmp/tty-q' -q --frames 2 ${fast[*]} >/dev/null" \
    "$tmp/tty-q.log" >/dev/null || fail "track -q on a terminal: exit $?"
"$httrack" track "$tmp/seq" -o "$tmp/notty" --frames 2 "${fast[@]}" >/dev/null 2>"$tmp/err"
! grep -q "frames/s" "$tmp/err" "$tmp/tty-q.log" || fail "a progress bar in a file or with -q"
# httrack render with each renderer: the same pixels, depth within 0.001 mm
# (the PLY's float points, in pixel order)
for r in "$gl" opencl; do
    "$httrack" render -o "$tmp/r-$r.png" --ply "$tmp/r-$r.ply" --renderer "$r" \
        -p middle_pip_flex=1.1 >/dev/null
done
python3 - "$tmp/r-$gl.ply" "$tmp/r-opencl.ply" <<'PY' || fail "render --renderer: the backends differ"
import struct, sys
def points(path):
    data = open(path, "rb").read()
    head, body = data.split(b"end_header\n", 1)
    n = int(head.split(b"element vertex ")[1].split(b"\n")[0])
    return list(struct.iter_unpack("<3f", body[:12 * n]))
a, b = points(sys.argv[1]), points(sys.argv[2])
worst = max(abs(p[2] - q[2]) for p, q in zip(a, b)) if len(a) == len(b) else float("inf")
print("render: %d and %d points, depth differs by at most %.3g mm" % (len(a), len(b), worst))
sys.exit(0 if len(a) > 3000 and len(a) == len(b) and worst <= 0.001 else 1)
PY
echo "ok"
