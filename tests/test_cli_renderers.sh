#!/usr/bin/env bash
# The GL renderers from the command line (OSMesa and EGL: the same shaders):
#  1. httrack info lists the renderers built, and at least one GL renderer;
#  2. a GL renderer this build lacks (meson -Dosmesa=disabled / -Degl=
#     disabled, or its -dev package missing) is one error before frame 0,
#     "built without ...", exit 1, no output folder;
#  3. with both built, httrack render --renderer egl writes the same depth
#     PNG and PLY bytes as --renderer osmesa, and httrack track with each
#     writes the same poses.csv and keypoints.csv, bit for bit.
#   test_cli_renderers.sh HTTRACK
set -euo pipefail
httrack=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

# 1.
"$httrack" info >"$tmp/info"
line=$(grep "^renderers built: " "$tmp/info") || fail "httrack info lists no renderers: $(cat "$tmp/info")"
echo "$line"
built() { echo "$line" | sed 's/ (not built.*//' | grep -qw "$1"; }
built opencl || fail "opencl is always built: $line"
built osmesa || built egl || fail "no GL renderer: $line"

"$httrack" synth -q -o "$tmp/seq" -n 3 >/dev/null
fast=(--alternations 1 --max-evals-palm 60 --max-evals-fingers 120)

# 2.
for r in osmesa egl; do
    built "$r" && continue
    echo "$line" | grep -q "not built: .*$r" || fail "info does not say $r is not built: $line"
    want=$([ "$r" = osmesa ] && echo "built without OSMesa" || echo "built without EGL")
    set +e
    "$httrack" track "$tmp/seq" -o "$tmp/out-$r" -q --renderer "$r" "${fast[@]}" 2>"$tmp/err"
    rc=$?
    "$httrack" render -o "$tmp/r-$r.png" --renderer "$r" 2>"$tmp/err-render"
    rc2=$?
    set -e
    [ "$rc" = 1 ] && [ "$(wc -l < "$tmp/err")" = 1 ] && grep -q "$want" "$tmp/err" &&
        [ ! -e "$tmp/out-$r" ] || fail "track --renderer $r, not built: exit $rc: $(cat "$tmp/err")"
    [ "$rc2" = 1 ] && grep -q "$want" "$tmp/err-render" && [ ! -e "$tmp/r-$r.png" ] ||
        fail "render --renderer $r, not built: exit $rc2: $(cat "$tmp/err-render")"
    echo "skipped the osmesa/egl comparison: $(cat "$tmp/err")"
done
if ! built osmesa || ! built egl; then
    echo "ok"
    exit 0
fi

# 3.
for r in osmesa egl; do
    "$httrack" render -o "$tmp/r-$r.png" --ply "$tmp/r-$r.ply" --renderer "$r" \
        -p middle_pip_flex=1.1 -p palm_tz=420 >/dev/null
    "$httrack" track "$tmp/seq" -o "$tmp/out-$r" -q --renderer "$r" "${fast[@]}" >"$tmp/sum-$r"
    grep -q "; renderer $r$" "$tmp/sum-$r" || fail "track --renderer $r: $(cat "$tmp/sum-$r")"
done
[ "$(stat -c %s "$tmp/r-egl.ply")" -gt 30000 ] || fail "render: a PLY of $(stat -c %s "$tmp/r-egl.ply") bytes"
cmp "$tmp/r-osmesa.png" "$tmp/r-egl.png" || fail "render: the depth PNGs differ"
cmp "$tmp/r-osmesa.ply" "$tmp/r-egl.ply" || fail "render: the PLYs differ"
for f in poses.csv keypoints.csv; do
    [ "$(wc -l < "$tmp/out-egl/$f")" = 4 ] || fail "track --renderer egl: $f has not 3 frames"
    cmp "$tmp/out-osmesa/$f" "$tmp/out-egl/$f" || fail "track: $f differs between osmesa and egl"
done
echo "ok: render and track give the same bytes with osmesa and egl"
