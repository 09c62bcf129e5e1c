#!/usr/bin/env bash
# The paper's experiment, reproduced: synthesize the 100-frame sequence,
# track it with the two-sided cost FD (the default), the paper's F, the
# silhouette cost and the exact d1 and d2 (the paper's direction, data to
# model, and d2 the other way), and track the harder variants (noise +
# missing pixels, a 5% larger hand, global palm motion, all three together)
# with FD and F, and the larger hands with FD after calibration
# (--calibrate 10); FD and F on the paper sequence again with the OSMesa
# renderer, beside the default one. Evaluates each run, draws the paper's Figure 4, and
# writes the table into docs/benchmarks.md between the "paper-table" markers.
#
# usage: tools/paper_experiment.sh [BUILD_DIR] [--no-doc]
#   --no-doc    leave docs/benchmarks.md alone (--no-readme: the old name)
#   D2_FRAMES   frames tracked with d1 and d2 (default 100, all; set it lower
#               when their time per frame makes the full run too long: the
#               table says so)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
BUILD=${1:-$ROOT/build}
WRITE_DOC=1
case "${2:-}" in --no-doc|--no-readme) WRITE_DOC=0 ;; esac
DOC="$ROOT/docs/benchmarks.md"
HT="$BUILD/tools/httrack"
OUT="$BUILD/paper"
D2_FRAMES=${D2_FRAMES:-100}
PY=${HT_VENV_PY:-$BUILD/venv/bin/python}
mkdir -p "$OUT"

synth() { # name, options...
    local name=$1; shift
    "$HT" synth -q --force -o "$OUT/seq-$name" "$@"
}
track() { # run name, sequence name, options...
    local run=$1 seq=$2; shift 2
    echo "== track $run"
    "$HT" track -q --force "$OUT/seq-$seq" -o "$OUT/run-$run" "$@" | tee "$OUT/run-$run.track.txt"
    # --partial: the d1/d2 runs may track only D2_FRAMES of them
    "$HT" eval --partial "$OUT/run-$run" "$OUT/seq-$seq" | tee "$OUT/run-$run.eval.txt"
}

synth paper
synth noisy --noise 2.5 --missing 0.05
synth large --shape large
synth motion --motion-mm 10 --motion-deg 5
synth all --noise 2.5 --missing 0.05 --shape large \
          --motion-mm 10 --motion-deg 5

track fd paper --cost fd
track f paper --cost f
track fd-osmesa paper --cost fd --renderer osmesa
track f-osmesa paper --cost f --renderer osmesa
track silhouette paper --cost silhouette
track d2 paper --cost d2 --frames "$D2_FRAMES"
track d2-model paper --cost d2-model --frames "$D2_FRAMES"
track d1 paper --cost d1 --frames "$D2_FRAMES"
for v in noisy large motion all; do
    track "fd-$v" "$v" --cost fd
    track "f-$v" "$v" --cost f
done
track fd-large-cal large --cost fd --calibrate 10
track fd-all-cal all --cost fd --calibrate 10

# The table, from the eval.json and stats.csv files of each run.
python3 - "$OUT" "$D2_FRAMES" > "$OUT/table.md" <<'EOF'
import csv, json, sys
out, d2_frames = sys.argv[1], sys.argv[2]
d2_seq = ("paper sequence" if int(d2_frames) >= 100 else
          f"paper sequence, first {d2_frames} frames")
rows = [
    ("fd", "paper sequence", "FD (two-sided, default)"),
    ("f", "paper sequence", "F (trilinear)"),
    ("fd-osmesa", "paper sequence", "FD (two-sided, default)"),
    ("f-osmesa", "paper sequence", "F (trilinear)"),
    ("silhouette", "paper sequence", "silhouette"),
    ("d2", d2_seq, "d2, data to model (the paper's eq. 2)"),
    ("d2-model", d2_seq, "d2, model to data"),
    ("d1", d2_seq, "d1, data to model (the paper's eq. 1)"),
]
variants = [("noisy", "noise 2.5 mm + 5% missing pixels"),
            ("large", "hand 5% larger than the model"),
            ("motion", "palm motion 10 mm + 5 deg / frame"),
            ("all", "all three together")]
for v, name in variants:
    rows.append((f"fd-{v}", name, "FD"))
    rows.append((f"f-{v}", name, "F (trilinear)"))
rows.append(("fd-large-cal", "hand 5% larger than the model", "FD, calibrated on 10 frames"))
rows.append(("fd-all-cal", "all three together", "FD, calibrated on 10 frames"))
print("| sequence | cost | renderer | middle PIP error (rad) | all 20 finger angles (rad) "
      "| keypoint error mean (mm) | worst frame (mm) | frames < 20 mm | s/frame "
      "| evaluations/frame |")
print("|---|---|---|---|---|---|---|---|---|---|")
def renderer(run):
    # the summary line of httrack track: "...; renderer opencl"
    for l in open(f"{out}/run-{run}.track.txt"):
        if l.startswith("track:") and "; renderer " in l:
            return l.rsplit("; renderer ", 1)[1].split()[0]
    return "?"
for run, seq, cost in rows:
    ev = json.load(open(f"{out}/run-{run}/eval.json"))["summary"]
    st = list(csv.DictReader(open(f"{out}/run-{run}/stats.csv")))
    n = len(st)
    spf = sum(float(r["t_total_s"]) for r in st) / n
    epf = sum(int(r["evals_palm"]) + int(r["evals_fingers"]) for r in st) / n
    u20 = ev["frames_with_max_keypoint_error_under"]["20mm"]
    print(f"| {seq} | {cost} | {renderer(run)} | {ev['middle_pip_error_rad']:.4f} "
          f"| {ev['finger_angle_error_rad']:.4f} | {ev['keypoint_error_mean_mm']:.2f} "
          f"| {ev['keypoint_error_max_mm']:.1f} | {100 * u20:.0f}% | {spf:.3f} | {epf:.0f} |")
print()
for run in ("fd-large-cal", "fd-all-cal"):
    line = [l for l in open(f"{out}/run-{run}.track.txt") if l.startswith("calibrate:")][0]
    line = line.strip().rsplit("; ", 1)[0]  # without the shape file's path
    print(f"`{run}`: the s/frame is the second pass's; before it, " +
          line.replace("calibrate: ", "the calibration (`track --calibrate 10`): ") + ".")
    print()
for run, label in (("fd", "FD (the default)"), ("f", "F")):
    st = list(csv.DictReader(open(f"{out}/run-{run}/stats.csv")))
    n = len(st)
    parts = {k: sum(float(r[k]) for r in st) / n for k in
             ("t_render_s", "t_cost_s", "t_volume_s", "t_optimizer_s", "t_segment_s",
              "t_total_s")}
    print(f"Time per frame with {label}, default settings ({n} frames): "
          f"render {parts['t_render_s']:.3f} s, cost reduction {parts['t_cost_s']:.3f} s, "
          f"EDT {parts['t_volume_s']:.4f} s, optimizer {parts['t_optimizer_s']:.4f} s, "
          f"segmentation {parts['t_segment_s']:.4f} s, total {parts['t_total_s']:.3f} s.")
    print()
EOF
cat "$OUT/table.md"

if [ -x "$PY" ] && "$PY" -c "import matplotlib" 2>/dev/null; then
    "$PY" "$ROOT/tools/plot_eval.py" "$OUT/seq-paper" "$OUT/run-fd=FD" "$OUT/run-f=F" \
        "$OUT/run-silhouette=silhouette" "$OUT/run-d2=d2" \
        -o "$OUT/fig4_middle_pip.png" --success "$OUT/success_rate.png"
fi

if [ "$WRITE_DOC" = 1 ]; then
    python3 - "$ROOT/tools" "$DOC" "$OUT/table.md" <<'EOF'
import sys
sys.path.insert(0, sys.argv[1])
from tool_common import write_between
write_between(sys.argv[2], "paper-table", open(sys.argv[3]).read().rstrip("\n") + "\n")
EOF
    echo "$DOC: table updated"
fi
