#!/usr/bin/env bash
# --shape NAME finds the shapes that ship with handtrack (shapes/*.json,
# copied to the build tree's shapes/ and installed to share/handtrack/shapes)
# from any folder; $HANDTRACK_SHAPE_PATH comes first; a path is a path; an
# unknown name says where it looked and which names are there.
#   test_cli_shapes.sh HTTRACK SHAPES_SOURCE_DIR
set -euo pipefail
httrack=$(realpath "$1")
shapes=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cd "$tmp" # a folder with no shapes in it

render() { "$httrack" render -o "$1" "${@:2}" >/dev/null; }
render default.png
render large-file.png --shape "$shapes/large.json"
render large-name.png --shape large
render default-name.png --shape default
cmp -s large-name.png large-file.png || fail "--shape large is not shapes/large.json"
cmp -s default-name.png default.png || fail "--shape default is not the default hand"
cmp -s large-name.png default.png && fail "--shape large renders the default hand"

# $HANDTRACK_SHAPE_PATH is looked in first: a 'large' of one's own
mkdir mine
echo '{"scale": 0.8}' > mine/large.json
HANDTRACK_SHAPE_PATH="$tmp/nowhere:$tmp/mine" render mine.png --shape large
cmp -s mine.png large-file.png && fail "HANDTRACK_SHAPE_PATH's large.json was not used"
render mine-file.png --shape mine/large.json
cmp -s mine.png mine-file.png || fail "HANDTRACK_SHAPE_PATH's large.json differs from the file"

# an unknown name: exit 1, one message naming where it looked and what is there
set +e
"$httrack" render -o x.png --shape larg 2>err
rc=$?
"$httrack" render -o y.png --shape /no/such.json 2>err2
rc2=$?
set -e
[ "$rc" = 1 ] || fail "--shape larg: exit $rc, want 1"
grep -q "no hand shape 'larg'" err || fail "--shape larg: $(cat err)"
grep -q "shapes there: .*large" err && grep -q "default" err || fail "names not listed: $(cat err)"
[ "$(wc -l < err)" = 1 ] || fail "more than one line: $(cat err)"
[ ! -e x.png ] || fail "--shape larg wrote x.png"
[ "$rc2" != 0 ] || fail "a missing shape file was accepted"
grep -q "/no/such.json" err2 || fail "the missing file is not named: $(cat err2)"
echo "ok: --shape names, HANDTRACK_SHAPE_PATH, unknown names"
