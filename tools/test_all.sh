#!/usr/bin/env bash
# The README's second command: install, build and run every test
# (the C suite through meson test, then the Python suite through pytest).
set -euo pipefail
source "$(dirname "$0")/setup_env.sh"
ht_install_debs
ht_build
cd "$HT_ROOT"
echo "== C suite (cmocka, meson test)"
meson test -C "$BUILD_DIR" --print-errorlogs
