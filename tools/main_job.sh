#!/usr/bin/env bash
# The README's first command: install, build, synthesize the paper's
# benchmark sequence (100 frames, 320x240), track it (the default two-sided
# cost FD: the paper's F plus a data-to-model term) and
# print the error and the time per frame.
set -euo pipefail
source "$(dirname "$0")/setup_env.sh"
ht_install_debs
ht_build
cd "$HT_ROOT"
HTTRACK="$BUILD_DIR/tools/httrack"
SEQ="$BUILD_DIR/paper/seq-paper"
RUN="$BUILD_DIR/paper/run-main"
"$HTTRACK" info | tail -n 1
echo "== synthesizing the paper's sequence into $SEQ"
"$HTTRACK" synth -q -o "$SEQ"
echo "== tracking it with the default settings (the two-sided cost FD)"
"$HTTRACK" track "$SEQ" -o "$RUN"
echo "== error against the ground truth"
"$HTTRACK" eval "$RUN" "$SEQ"
