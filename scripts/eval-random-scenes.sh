#!/bin/bash
# Robustness of the default task: renders random scenes (once; kept in WORK) and evaluates the
# detector on each, one line per seed, then how many are perfect (recall and precision 1.0 for
# every class). Usage: scripts/eval-random-scenes.sh [WORK_DIR] [SEED...]
# Default: /tmp/vfix-random-scenes, the 56 seeds of docs/perception.md (1, 3-13, 22, 23, 25, 26, 30-69).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
vfix="${VFIX:-$here/build/tools/vfix}"
[ -x "$vfix" ] || { echo "eval-random-scenes: $vfix not built (run scripts/build.sh)" >&2; exit 1; }
work="${1:-/tmp/vfix-random-scenes}"
shift || true
seeds=("$@")
[ ${#seeds[@]} -gt 0 ] || seeds=(1 3 4 5 6 7 8 9 10 11 12 13 22 23 25 26 $(seq 30 69))
mkdir -p "$work"
perfect=0
for s in "${seeds[@]}"; do
  d="$work/s$s"
  [ -f "$d/frames.csv" ] || "$vfix" render-dataset --out "$d" --seed "$s" --frames 2 > /dev/null
  line=$("$vfix" detect "$d" --out "$work/detect_s$s" --evaluate --no-images 2>&1 | grep '^  evaluate' | sed 's/^  evaluate //' | tr -s ' ' | tr '\n' ' ')
  echo "seed $s: $line"
  classes=$(grep -o 'recall' <<< "$line" | wc -l)
  exact=$(grep -o 'recall 1.000 precision 1.000' <<< "$line" | wc -l)
  if [ "$classes" -gt 0 ] && [ "$classes" -eq "$exact" ]; then perfect=$((perfect + 1)); fi
done
echo "perfect: $perfect of ${#seeds[@]} scenes"
