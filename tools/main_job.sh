#!/usr/bin/env bash
# The README's first command: install, build, synthesize the paper's
# benchmark sequence, and report on it.
set -euo pipefail
source "$(dirname "$0")/setup_env.sh"
ht_install_debs
ht_build
cd "$HT_ROOT"
HTTRACK="$BUILD_DIR/tools/httrack"
SEQ="$BUILD_DIR/paper"
echo "== synthesizing the paper's sequence into $SEQ"
"$HTTRACK" synth -o "$SEQ"
"$HTTRACK" info
