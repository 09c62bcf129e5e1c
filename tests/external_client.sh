#!/usr/bin/env bash
# Installs the build into a temporary prefix, then compiles and runs
# tests/external/client.c with nothing but `pkg-config --cflags --libs
# handtrack` -- no source tree include paths, and no other .pc file.
set -euo pipefail
build=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
meson install -C "$build" --destdir "$tmp" --quiet >/dev/null
prefix=$(meson introspect "$build" --buildoptions |
         python3 -c 'import json,sys; print([o["value"] for o in json.load(sys.stdin) if o["name"]=="prefix"][0])')
libdir=$(meson introspect "$build" --buildoptions |
         python3 -c 'import json,sys; print([o["value"] for o in json.load(sys.stdin) if o["name"]=="libdir"][0])')
root="$tmp$prefix"
case "$libdir" in /*) lib="$tmp$libdir" ;; *) lib="$root/$libdir" ;; esac
# Only handtrack.pc is visible, as on a machine with the runtime packages of
# OSMesa or EGL, OpenCL, libpng and cJSON but none of their -dev packages (.pc files).
export PKG_CONFIG_LIBDIR="$lib/pkgconfig"
unset PKG_CONFIG_PATH
# The .pc file names the real prefix; point pkg-config at the staged copy.
flags=$(pkg-config --define-variable=prefix="$root" --cflags --libs handtrack)
# a shared link needs -lhandtrack alone; --static adds the libraries under it
# (docs/reference.md: OpenCL, libpng, cJSON and the renderer's)
for l in $(pkg-config --libs-only-l handtrack); do
    [ "$l" = -lhandtrack ] || { echo "pkg-config --libs: $l beside -lhandtrack" >&2; exit 1; }
done
static=" $(pkg-config --static --libs-only-l handtrack) "
for l in -lhandtrack -lOpenCL -lpng16 -lcjson -lm; do
    case "$static" in *" $l "*) ;; *) echo "pkg-config --static: no $l in$static" >&2; exit 1 ;; esac
done
cc -std=c11 -Wall -Wextra -Werror "$src/external/client.c" -o "$tmp/client" $flags
LD_LIBRARY_PATH="$lib" "$tmp/client"
# the example program builds the same way, as its comment says
cc -std=c11 -Wall -Wextra -Werror "$src/../examples/track_sequence.c" -o "$tmp/track_sequence" $flags
LD_LIBRARY_PATH="$lib" "$tmp/track_sequence" 2>/dev/null && exit 1 || [ $? = 2 ]
# the installed httrack finds the installed shapes by name from any folder
# (beside it: PREFIX/share/handtrack/shapes), and the man pages are there
bindir=$(meson introspect "$build" --buildoptions |
         python3 -c 'import json,sys; print([o["value"] for o in json.load(sys.stdin) if o["name"]=="bindir"][0])')
case "$bindir" in /*) bin="$tmp$bindir" ;; *) bin="$root/$bindir" ;; esac
[ -f "$root/share/handtrack/shapes/large.json" ] || { echo "shapes not installed" >&2; exit 1; }
(cd "$tmp" && LD_LIBRARY_PATH="$lib" HANDTRACK_SHAPE_PATH= "$bin/httrack" render --shape large \
     -o "$tmp/large.png" >/dev/null)
if [ -f "$build/tools/httrack.1" ]; then # built when help2man is there
    for p in httrack httrack-track httrack-synth; do
        [ -s "$root/share/man/man1/$p.1" ] || { echo "man page $p.1 not installed" >&2; exit 1; }
    done
fi
# and as C++
if command -v c++ >/dev/null; then
    c++ -x c++ -std=c++17 -Wall -Wextra -Werror "$src/external/client.c" -o "$tmp/client_cxx" $flags
    LD_LIBRARY_PATH="$lib" "$tmp/client_cxx"
fi
