#!/usr/bin/env bash
# examples/track_sequence.c, a user's program on the public API alone,
# gives the same poses, bit for bit, as `httrack track` with the same
# (default) settings on a synthetic sequence.
#   test_example.sh HTTRACK TRACK_SEQUENCE
set -euo pipefail
httrack=$1 example=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$httrack" synth -q -o "$tmp/seq" -n 3 >/dev/null
"$httrack" track -q "$tmp/seq" -o "$tmp/cli" >/dev/null
"$example" "$tmp/seq" "$tmp/example.csv" > "$tmp/out"
cat "$tmp/out"
[ "$(grep -c '^frame [0-9]*: HT_OK' "$tmp/out")" = 3 ] || fail "not 3 frames tracked"
grep -q "3 frames tracked on" "$tmp/out" || fail "no summary line"
cmp "$tmp/example.csv" "$tmp/cli/poses.csv" || fail "the example's poses differ from httrack track's"
set +e
"$example" "$tmp/nowhere" "$tmp/x.csv" 2>"$tmp/err"
rc=$?
set -e
[ "$rc" = 1 ] && grep -q "camera.json" "$tmp/err" || fail "a missing sequence: exit $rc"
echo "ok: the example's poses are httrack track's, bit for bit"
