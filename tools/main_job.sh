#!/usr/bin/env bash
# The README's first command: install, build, synthesize the paper's
# benchmark sequence (100 frames, 320x240), track it (the default two-sided
# cost FD: the paper's F plus a data-to-model term) and
# print the error and the time per frame; then draw the paper's Figure 4
# (tools/plot_eval.py, in a venv under the build folder for matplotlib) and
# the tracked model on three frames (httrack overlay), and print their paths.
set -euo pipefail
source "$(dirname "$0")/setup_env.sh"
ht_install_debs
ht_build
ht_venv
cd "$HT_ROOT"
HTTRACK="$BUILD_DIR/tools/httrack"
SEQ="$BUILD_DIR/paper/seq-paper"
RUN="$BUILD_DIR/paper/run-main"
"$HTTRACK" info | tail -n 1
echo "== synthesizing the paper's sequence into $SEQ"
"$HTTRACK" synth -q --force -o "$SEQ"
echo "== tracking it with the default settings (the two-sided cost FD)"
"$HTTRACK" track "$SEQ" -o "$RUN" --force
echo "== error against the ground truth"
"$HTTRACK" eval "$RUN" "$SEQ"
echo "== Figure 4 and the model drawn on frames 0, 50 and 99"
"$HT_VENV_PY" tools/plot_eval.py "$SEQ" "$RUN=FD" -o "$RUN/fig4.png" | tail -n 1
"$HTTRACK" overlay -q "$SEQ" "$RUN" -o "$RUN/overlay" --frames 0,50,99 >/dev/null
echo "Figure 4: $RUN/fig4.png"
echo "overlays: $RUN/overlay/000000.png $RUN/overlay/000050.png $RUN/overlay/000099.png"
