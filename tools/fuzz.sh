#!/usr/bin/env bash
# Builds and runs one libFuzzer target from its seed corpus, at nice 19.
#
#   tools/fuzz.sh TARGET SECONDS [libFuzzer flags...]
#
# TARGET: png, json, csv or track (tests/fuzz/fuzz_TARGET.c). The build is
# its own: clang, -fsanitize=fuzzer,address,undefined, in $FUZZ_BUILD_DIR
# (default build-fuzz). The run starts from tests/fuzz/corpus/TARGET/ and
# adds what it finds to $FUZZ_BUILD_DIR/corpus/TARGET/ (the checked-in seeds
# stay as they are); crashes land in $FUZZ_BUILD_DIR/crashes/TARGET/. The
# last line printed is "fuzz TARGET: N execs in S s, C crashes".
# Needs clang and libclang-rt-14-dev (installed with apt-get when missing).
set -euo pipefail

usage() { echo "usage: $0 png|json|csv|track SECONDS [libFuzzer flags...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
TARGET=$1
SECONDS_=$2
shift 2
case "$TARGET" in png|json|csv|track) ;; *) usage ;; esac
case "$SECONDS_" in ''|*[!0-9]*) usage ;; esac

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FUZZ_BUILD_DIR:-$ROOT/build-fuzz}
case "$BUILD" in /*) ;; *) BUILD="$ROOT/$BUILD" ;; esac

# clang 14 and its sanitizer/libFuzzer runtimes (Debian 12)
need=""
for p in clang libclang-rt-14-dev; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
        need="$need $p"
done
if [ -n "$need" ]; then
    sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $need
fi

# The library's modules, built by clang with the sanitizers and coverage
# (fuzzer-no-link); the target links the static library.
if [ ! -f "$BUILD/build.ninja" ]; then
    CC=clang CXX=clang++ nice -n 19 meson setup "$BUILD" "$ROOT" \
        -Dbuildtype=debugoptimized -Db_sanitize=address,undefined -Db_lundef=false \
        -Dc_args='-fsanitize=fuzzer-no-link -fno-sanitize-recover=undefined' \
        -Dtests=disabled >/dev/null
fi
nice -n 19 ninja -C "$BUILD" src/libhandtrack.a >/dev/null
nice -n 19 clang -g -O1 -std=c11 -D_POSIX_C_SOURCE=200809L \
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -I "$ROOT/include" -I "$BUILD/include" -I "$ROOT/tests/fuzz" \
    "$ROOT/tests/fuzz/fuzz_$TARGET.c" "$BUILD/src/libhandtrack.a" \
    $(pkg-config --libs osmesa 2>/dev/null) $(pkg-config --libs egl 2>/dev/null) \
    $(pkg-config --libs OpenCL libpng libcjson zlib) -lm -pthread \
    -o "$BUILD/fuzz_$TARGET"

mkdir -p "$BUILD/corpus/$TARGET" "$BUILD/crashes/$TARGET"
LOG="$BUILD/fuzz_$TARGET.log"
# PoCL/llvmpipe leaks are theirs (tests/sanitizers/lsan.supp); a finding in
# handtrack stops the run and leaves crash-*/leak-*/timeout-* files.
export ASAN_OPTIONS=${ASAN_OPTIONS:-halt_on_error=1:abort_on_error=1:print_stacktrace=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$ROOT/tests/sanitizers/lsan.supp}
max_len=4096
[ "$TARGET" = track ] && max_len=8192
[ "$TARGET" = png ] && max_len=16384
set +e
nice -n 19 "$BUILD/fuzz_$TARGET" -max_total_time="$SECONDS_" -max_len=$max_len \
    -timeout=60 -rss_limit_mb=4096 -print_final_stats=1 \
    -artifact_prefix="$BUILD/crashes/$TARGET/" "$@" \
    "$BUILD/corpus/$TARGET" "$ROOT/tests/fuzz/corpus/$TARGET" 2>&1 | tee "$LOG" |
    grep -E '^(#[0-9]+ +(INITED|DONE|pulse)|==[0-9]+==|SUMMARY|stat::|Done )' || true
rc=${PIPESTATUS[0]}
set -e
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$LOG" | tail -1)
crashes=$(find "$BUILD/crashes/$TARGET" -type f | wc -l)
echo "fuzz $TARGET: ${execs:-?} execs in $SECONDS_ s, $crashes crash files (exit $rc, log $LOG)"
exit "$rc"
