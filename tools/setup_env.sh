# Sourced by tools/main_job.sh and tools/test_all.sh: installs what the
# project needs on Debian 12 and builds it. Safe to run again: packages that
# are there are not reinstalled, and an existing build folder is reused.
#
#   BUILD_DIR   build folder (default: build)
#   HT_PYTHON   Python for the venv (default: /usr/bin/python3, else python3)
set -eu

HT_ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD_DIR=${BUILD_DIR:-build}
case "$BUILD_DIR" in /*) ;; *) BUILD_DIR="$HT_ROOT/$BUILD_DIR" ;; esac
export HT_ROOT BUILD_DIR

# libosmesa6-dev and libegl-dev (+ libgl-dev for GL/glcorearb.h, Mesa's EGL
# vendor and its swrast driver) give the two GL renderers; a Mesa without
# OSMesa (25.1 and later) builds with EGL alone: drop libosmesa6-dev here.
HT_DEBS="build-essential pkg-config meson ninja-build \
libosmesa6-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri ocl-icd-opencl-dev opencl-headers pocl-opencl-icd clinfo \
libcmocka-dev libpng-dev libcjson-dev python3 python3-venv python3-dev help2man groff-base \
ffmpeg libgif-dev strace"

ht_install_debs() {
    local missing=""
    for p in $HT_DEBS; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
            missing="$missing $p"
    done
    [ -z "$missing" ] && return 0
    echo "== installing Debian packages:$missing"
    local sudo=""
    if [ "$(id -u)" != 0 ]; then
        command -v sudo >/dev/null || { echo "need root (or sudo) to install:$missing" >&2; return 1; }
        sudo=sudo
    fi
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing
}

ht_build() {
    cd "$HT_ROOT"
    if [ -f "$BUILD_DIR/build.ninja" ]; then
        meson configure "$BUILD_DIR" -Dwerror=true >/dev/null
    else
        meson setup "$BUILD_DIR" -Dwerror=true -Dtests=enabled -Dman=enabled
    fi
    ninja -C "$BUILD_DIR"
}

# A venv under the build folder with the Python side's packages.
ht_venv() {
    local py=${HT_PYTHON:-}
    [ -n "$py" ] || { [ -x /usr/bin/python3 ] && py=/usr/bin/python3 || py=python3; }
    if [ ! -x "$BUILD_DIR/venv/bin/python" ]; then
        "$py" -m venv "$BUILD_DIR/venv"
    fi
    "$BUILD_DIR/venv/bin/python" -m pip install -q --disable-pip-version-check \
        -r "$HT_ROOT/bindings/python/requirements-dev.txt"
    "$BUILD_DIR/venv/bin/python" -m pip install -q --disable-pip-version-check \
        --no-deps --no-build-isolation -e "$HT_ROOT/bindings/python" 2>/dev/null ||
    "$BUILD_DIR/venv/bin/python" -m pip install -q --disable-pip-version-check \
        --no-deps "$HT_ROOT/bindings/python"
    HT_VENV_PY="$BUILD_DIR/venv/bin/python"
    export HT_VENV_PY
}

# The C suite a second time, under AddressSanitizer and UndefinedBehavior-
# Sanitizer, in its own build folder (ASAN_BUILD_DIR, default build-asan):
# any report fails the run. LeakSanitizer ignores only the leaks of Mesa,
# LLVM, PoCL and the loader listed in tests/sanitizers/lsan.supp.
# verify_asan_link_order=0 is for external_client, a program built without
# -fsanitize that loads the sanitized libhandtrack. intercept_tls_get_addr=0:
# LeakSanitizer's list of dynamic TLS blocks could hold a stale range after
# PoCL unloads a kernel's library, and its tracer then crashed at exit
# ("Tracer caught signal 11", test_threads, 2026-12-25; whether it did
# depended on the environment's size, so a clean clone could meet it).
# Dynamic TLS is then not tracked, and so not scanned. (hardening helper)
ht_sanitized_suite() {
    local dir=${ASAN_BUILD_DIR:-build-asan}
    case "$dir" in /*) ;; *) dir="$HT_ROOT/$dir" ;; esac
    cd "$HT_ROOT"
    if [ ! -f "$dir/build.ninja" ]; then
        meson setup "$dir" -Dbuildtype=debugoptimized -Dwerror=true -Dtests=enabled \
            -Db_sanitize=address,undefined -Db_lundef=false
    fi
    ninja -C "$dir"
    # HT_TEST_FRAMES: test_tracker's sequences tracked over 4 frames, not 10
    # (the same code; the unsanitized suite keeps all 10)
    HT_TEST_FRAMES=4 \
    ASAN_OPTIONS=halt_on_error=1:abort_on_error=1:detect_leaks=1:print_stacktrace=1:verify_asan_link_order=0:intercept_tls_get_addr=0 \
    UBSAN_OPTIONS=halt_on_error=1:abort_on_error=1:print_stacktrace=1 \
    LSAN_OPTIONS=suppressions=$HT_ROOT/tests/sanitizers/lsan.supp:print_suppressions=0 \
        meson test -C "$dir" --print-errorlogs --timeout-multiplier 3
}

# The threaded tests once more, under ThreadSanitizer, in their own build
# folder (TSAN_BUILD_DIR, default build-tsan): test_threads runs two
# trackers on two threads at once. Only the targets it needs are built. A
# report fails the run; tests/sanitizers/tsan.supp ignores only what Mesa,
# LLVM and PoCL do among their own threads. (hardening helper)
ht_thread_sanitized_suite() {
    local dir=${TSAN_BUILD_DIR:-build-tsan}
    case "$dir" in /*) ;; *) dir="$HT_ROOT/$dir" ;; esac
    cd "$HT_ROOT"
    if [ ! -f "$dir/build.ninja" ]; then
        meson setup "$dir" -Dbuildtype=debugoptimized -Dwerror=true -Dtests=enabled \
            -Dman=disabled -Db_sanitize=thread -Db_lundef=false
    fi
    ninja -C "$dir" tests/test_threads
    # the two tests that run two trackers at once (the others run one)
    HT_TEST_FILTER='test_two_threads_*' \
    TSAN_OPTIONS="halt_on_error=1:abort_on_error=1:exitcode=66:second_deadlock_stack=1:suppressions=$HT_ROOT/tests/sanitizers/tsan.supp" \
        meson test -C "$dir" --no-rebuild --print-errorlogs --timeout-multiplier 4 test_threads
}

# The build with one GL renderer missing (design.md: either of OSMesa and
# EGL can be left out, e.g. on a Mesa without OSMesa): for each, a build of
# httrack with it disabled (build-noosmesa, build-noegl), whose `info` lists
# the renderers without it, whose `render` works with the other GL renderer
# and gives the same PNG as the main build, and which refuses the missing
# one with "built without" (exit 1).
ht_one_gl_renderer_builds() {
    local x other dir
    cd "$HT_ROOT"
    for x in osmesa egl; do
        other=$([ "$x" = osmesa ] && echo egl || echo osmesa)
        dir="$HT_ROOT/build-no$x"
        if [ ! -f "$dir/build.ninja" ]; then
            meson setup "$dir" -Dwerror=true -Dtests=disabled -Dman=disabled "-D$x=disabled" >/dev/null
        fi
        ninja -C "$dir" tools/httrack >/dev/null
        "$dir/tools/httrack" info | grep -q "^renderers built: .*(not built: $x)" ||
            { echo "build-no$x: httrack info: $("$dir/tools/httrack" info | head -2)" >&2; return 1; }
        "$dir/tools/httrack" render --renderer "$other" -o "$dir/hand.png" -p index_pip_flex=0.7 >/dev/null
        "$BUILD_DIR/tools/httrack" render --renderer "$other" -o "$dir/hand-main.png" -p index_pip_flex=0.7 >/dev/null
        cmp -s "$dir/hand.png" "$dir/hand-main.png" ||
            { echo "build-no$x: render --renderer $other differs from the main build's" >&2; return 1; }
        local rc=0
        "$dir/tools/httrack" render --renderer "$x" -o "$dir/none.png" 2>"$dir/err.txt" >/dev/null || rc=$?
        [ "$rc" = 1 ] && grep -q "built without" "$dir/err.txt" && [ ! -e "$dir/none.png" ] ||
            { echo "build-no$x: --renderer $x: exit $rc: $(cat "$dir/err.txt")" >&2; return 1; }
        echo "build-no$x: built; renders with $other as the main build does; refuses $x (exit 1, built without)"
    done
}
