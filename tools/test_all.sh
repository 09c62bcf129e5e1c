#!/usr/bin/env bash
# The README's second command: install, build and run every test: the C
# suite (cmocka, through meson test), the Python suite (pytest, two
# workers), the C suite under ASan + UBSan, the threaded tests under
# TSan, and httrack built with each GL renderer left out.
set -euo pipefail
source "$(dirname "$0")/setup_env.sh"
ht_install_debs
ht_build
ht_venv
cd "$HT_ROOT"
echo "== C suite (cmocka, meson test)"
meson test -C "$BUILD_DIR" --print-errorlogs
echo "== Python suite (pytest)"
HANDTRACK_LIBRARY="$BUILD_DIR/src/libhandtrack.so" HANDTRACK_CLI="$BUILD_DIR/tools/httrack" \
    "$HT_VENV_PY" -m pytest -q -n 2 bindings/python/tests
# hardening: the C suite again under ASan + UBSan (build-asan)
echo "== C suite under AddressSanitizer + UBSan (meson test, build-asan)"
ht_sanitized_suite
# two trackers on two threads at once under ThreadSanitizer (build-tsan)
echo "== threads under ThreadSanitizer (test_threads, build-tsan)"
ht_thread_sanitized_suite
# the build with either GL renderer left out (build-noosmesa, build-noegl)
echo "== builds with one GL renderer (build-noosmesa, build-noegl)"
ht_one_gl_renderer_builds
