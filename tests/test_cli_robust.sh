#!/usr/bin/env bash
# httrack track loses nothing: in a synthetic 6-frame sequence, frame 2's PNG
# is deleted and frame 4's truncated. The run must name both files on
# stderr, track frames 0, 1, 3 and 5 (status HT_OK in stats.csv), exit 1,
# write a row for every frame (6 rows, frames 0..5 in order, the skipped
# frames carrying the previous pose), and leave no temporary file behind.
#   test_cli_robust.sh HTTRACK
set -euo pipefail
httrack=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$httrack" synth -o "$tmp/seq" -n 6 -q >/dev/null
rm "$tmp/seq/depth/000002.png"
head -c 100 "$tmp/seq/depth/000004.png" > "$tmp/trunc" && mv "$tmp/trunc" "$tmp/seq/depth/000004.png"

set +e
"$httrack" track "$tmp/seq" -o "$tmp/out" --backend c --alternations 1 \
    --max-evals-palm 60 --max-evals-fingers 120 >"$tmp/stdout" 2>"$tmp/stderr"
rc=$?
set -e
cat "$tmp/stderr" >&2
[ "$rc" = 1 ] || fail "exit status $rc, want 1"
grep -q "frame 2 (.*000002\.png) skipped" "$tmp/stderr" || fail "frame 2 (000002.png) not reported"
grep -q "frame 4 (.*000004\.png) skipped" "$tmp/stderr" || fail "frame 4 (000004.png) not reported"
[ "$(grep -c skipped "$tmp/stderr")" = 2 ] || fail "other frames reported as skipped"
grep -q "2 failed" "$tmp/stdout" || fail "summary does not count 2 failed frames: $(cat "$tmp/stdout")"

for f in poses.csv keypoints.csv stats.csv; do
    [ -f "$tmp/out/$f" ] || fail "$f missing"
    [ "$(wc -l < "$tmp/out/$f")" = 7 ] || fail "$f: want a header and 6 rows"
    [ "$(tail -n +2 "$tmp/out/$f" | cut -d, -f1 | tr '\n' ' ')" = "0 1 2 3 4 5 " ] ||
        fail "$f: frames not 0..5 in order"
done
status() { awk -F, -v k="$1" 'NR == k + 2 { print $2 }' "$tmp/out/stats.csv"; }
for k in 0 1 3 5; do [ "$(status $k)" = HT_OK ] || fail "frame $k status $(status $k)"; done
for k in 2 4; do [ "$(status $k)" != HT_OK ] || fail "frame $k has status HT_OK"; done
# a skipped frame keeps the previous pose; the next tracked frame moves on
row() { awk -v k="$1" 'NR == k + 2' "$tmp/out/poses.csv" | cut -d, -f2-; }
[ "$(row 2)" = "$(row 1)" ] || fail "frame 2 does not carry frame 1's pose"
[ "$(row 3)" != "$(row 2)" ] || fail "frame 3 was not tracked"
[ -z "$(find "$tmp/out" -type f ! -name '*.csv' ! -name run.json)" ] || fail "temporary files left: $(ls -a "$tmp/out")"
echo "ok: frames 2 and 4 reported by name, 0 1 3 5 tracked, 6 rows, exit 1"
