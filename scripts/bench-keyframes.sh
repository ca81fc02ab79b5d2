#!/bin/bash
# The detector's time per frame on keyframes against OpenCV's SGBM_3WAY alone in the same run:
# renders (once) a sequence whose camera moves far between frames (0.2 s apart, up to 8 cm and
# 12 degrees off its mean pose each frame: for seed 1001, 1-18 cm and 9-20 degrees from one frame
# to the next), then runs
# build/perception/vfix_bench_perception on it and on a bundled frame. Prints the benchmarks'
# medians and the ratio the issue's target is on (keyframe median / SGBM median).
# Usage: scripts/bench-keyframes.sh [WORK_DIR] [SEED]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
work="${1:-/tmp/vfix-keyframes}"
seed="${2:-1001}"
bench="$here/build/perception/vfix_bench_perception"
[ -x "$bench" ] || { echo "bench-keyframes: $bench not built (run scripts/build.sh)" >&2; exit 1; }
if [ ! -f "$work/frames.csv" ]; then
  "$here/build/tools/vfix" render-dataset --out "$work" --seed "$seed" --frames 8 --frame-interval 0.2 \
    --camera-jitter-m 0.08 --camera-jitter-deg 12 >&2
fi
VFIX_BENCH_KEYFRAMES="$work" "$bench" --benchmark_filter='BM_DetectKeyframes|BM_DetectFrame/|BM_Sgbm3WayFullFrame' \
  --benchmark_format=csv 2>/dev/null | tee "$work/bench.csv" | awk -F, '/_median"?,/ { gsub(/"/, "", $1); print $1 ": " $3 " ms" }'
awk -F, '/BM_DetectKeyframes\/repeats:5_median/ { k = $3 } /BM_Sgbm3WayFullFrame\/repeats:3_median/ { s = $3 }
  END { if (k && s) printf "keyframes / SGBM_3WAY: %.2f (target <= 0.22)\n", k / s }' "$work/bench.csv"
