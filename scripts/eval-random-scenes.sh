#!/bin/bash
# The detector on random scenes: renders each seed of a split once (kept in WORK; resumable),
# runs `vfix detect DIR --evaluate` (the dataset's own task.yaml: its fixture's size), and prints
# one table: per class recall, precision, mean / p95 / max error over every sighting, and the
# milliseconds per frame (median, p95), with the split it ran on.
# Usage: scripts/eval-random-scenes.sh [--split tuning|validation] [--work DIR] [--frames N]
#                                      [--seeds "S1 S2 ..."] [--world default|wide]
#                                      [--stated-height-error-mm E] [--stated-size-error-mm EL EW]
#                                      [-- more render-dataset options]
# --world wide: M6-M16 bolts 20-80 mm long, a quarter with flange heads and a quarter with
# socket-cap heads, half with modelled threads, half in a real finish (bright zinc, black oxide,
# brass, stainless), the fixture's hole 5-10 mm in radius, its paint's hue 200-260 deg (stated in
# the dataset's task.yaml) and its gloss 0.3-1, 2-4 distractors of which 60 % look like parts, up to
# two extra lights, plain to glossy tables, blur, noise, JPEG, a 0.2 px stereo calibration error
# and a 0.5 mm / 0.05 deg camera pose error (docs/perception.md, "Scenes it was not tuned on").
# --stated-height-error-mm E: the task each scene is detected with states the fixture's height E mm
# off the truth (a copy of the dataset's task.yaml, WORK/task_sS.yaml); E = none states none.
# --stated-size-error-mm EL EW: likewise its length EL and its width EW mm off.
# The second renderer: -- --renderer povray (about 15 s a stereo pair; installs Debian's povray
# when missing).
# The splits are data/splits/perception_seeds.txt; render options change the scenes (and so the
# WORK folder to use).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
vfix="${VFIX:-$here/build/tools/vfix}"
[ -x "$vfix" ] || { echo "eval-random-scenes: $vfix not built (run scripts/build.sh)" >&2; exit 1; }
split=tuning work="" frames=2 seeds="" world=default height_error="" length_error="" width_error=""
render_options=()
while [ $# -gt 0 ]; do
  case "$1" in
    --split) split="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --frames) frames="$2"; shift 2 ;;
    --seeds) seeds="$2"; split=custom; shift 2 ;;
    --world) world="$2"; shift 2 ;;
    --stated-height-error-mm)
      [[ "${2-}" =~ ^-?[0-9.]+$ || "${2-}" = none ]] ||
        { echo "eval-random-scenes: --stated-height-error-mm needs a number (mm) or none" >&2; exit 2; }
      height_error="$2"; shift 2 ;;
    --stated-size-error-mm)
      [[ "${2-}" =~ ^-?[0-9.]+$ && "${3-}" =~ ^-?[0-9.]+$ ]] ||
        { echo "eval-random-scenes: --stated-size-error-mm needs two numbers (length and width error, mm)" >&2; exit 2; }
      length_error="$2" width_error="$3"; shift 3 ;;
    --) shift; render_options=("$@"); break ;;
    -h|--help) sed -n "2,22p" "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "eval-random-scenes: unknown option $1 (--help lists them)" >&2; exit 2 ;;
  esac
done
case "$world" in
  default) ;;
  wide)
    render_options=(--bolt-sizes 6 16 --bolt-length 0.02 0.08 --flange-share 0.25 --socket-cap-share 0.25
      --threaded-share 0.5 --finish-share 0.5 --fixture-hole-radius 0.005 0.01 --fixture-hue 200 260
      --fixture-gloss 0.3 1 --distractors 2 4 --lookalike-share 0.6
      --extra-lights 2 --table-contrast 0.2 1 --table-gloss 0 0.8 --blur-px 0 1 --noise 0 3 --jpeg-quality 80 95
      --stereo-error-px 0.2 --pose-error-mm 0.5 --pose-error-deg 0.05 "${render_options[@]}") ;;
  *) echo "eval-random-scenes: --world $world: default or wide" >&2; exit 2 ;;
esac
split_file="$here/data/splits/perception_seeds.txt"
if [ -z "$seeds" ]; then
  seeds=$(sed -n "s/^$split: //p" "$split_file")
  [ -n "$seeds" ] || { echo "eval-random-scenes: no split '$split' in $split_file (tuning, validation)" >&2; exit 2; }
fi
povray=$([[ " ${render_options[*]} " == *" povray "* ]] && echo 1 || true)
work="${work:-/tmp/vfix-random-scenes-$split$([ "$world" = default ] || echo "-$world")${povray:+-povray}}"
if [ -n "$povray" ] && ! command -v povray > /dev/null; then
  echo "eval-random-scenes: installing Debian's povray (the second renderer)" >&2
  sudo_=$([ "$(id -u)" = 0 ] || echo sudo)
  $sudo_ apt-get install -y povray > /dev/null
fi
mkdir -p "$work"
# The scenes kept in WORK are reused: they must have been rendered with the same options.
stamp="frames $frames; ${render_options[*]}"
if [ -f "$work/render_options.txt" ]; then
  [ "$(cat "$work/render_options.txt")" = "$stamp" ] || {
    echo "eval-random-scenes: $work holds scenes rendered with other options ($(cat "$work/render_options.txt"));" \
      "name another folder with --work" >&2
    exit 2
  }
elif [ -n "$(ls -A "$work")" ]; then
  echo "eval-random-scenes: $work is not empty and does not say how its scenes were rendered; name another folder with --work" >&2
  exit 2
else
  echo "$stamp" > "$work/render_options.txt"
fi
n=$(wc -w <<< "$seeds")
i=0
for s in $seeds; do
  i=$((i + 1))
  d="$work/s$s"
  if [ ! -f "$d/frames.csv" ]; then
    "$vfix" render-dataset --out "$d.partial" --seed "$s" --frames "$frames" "${render_options[@]}" > /dev/null 2>&1
    rm -rf "$d" && mv "$d.partial" "$d"
  fi
  task=()
  if [ -n "$height_error$length_error" ]; then
    # A key the dataset's task does not state would be left unchanged without a word.
    for key in ${height_error:+fixture_height_m} ${length_error:+fixture_length_m fixture_width_m}; do
      grep -q "^ *$key:" "$d/task.yaml" ||
        { echo "eval-random-scenes: $d/task.yaml states no $key to put off" >&2; exit 2; }
    done
    awk -v eh="${height_error:-0}" -v el="${length_error:-0}" -v ew="${width_error:-0}" '
      /^ *fixture_height_m:/ { if (eh != "none") printf "  fixture_height_m: %.5f\n", $2 + eh / 1000; next }
      /^ *fixture_length_m:/ { printf "  fixture_length_m: %.5f\n", $2 + el / 1000; next }
      /^ *fixture_width_m:/ { printf "  fixture_width_m: %.5f\n", $2 + ew / 1000; next }
      { print }' "$d/task.yaml" > "$work/task_s$s.yaml"
    task=(--task "$work/task_s$s.yaml")
  fi
  "$vfix" detect "$d" "${task[@]}" --out "$work/detect_s$s" --evaluate --no-images > "$work/detect_s$s.txt" 2>&1 ||
    { echo "eval-random-scenes: detect failed on seed $s (see $work/detect_s$s.txt)" >&2; exit 1; }
  printf '\reval-random-scenes: %d/%d scenes' "$i" "$n" >&2
done
echo >&2
renderer=MuJoCo
for ((k = 0; k + 1 < ${#render_options[@]}; ++k)); do
  [ "${render_options[k]}" = --renderer ] && [ "${render_options[k + 1]}" = povray ] && renderer=POV-Ray
done
height_note=$([ "$height_error" = none ] && echo " no fixture height stated;" || echo "${height_error:+ stated fixture height off by $height_error mm;}")
echo "world: $world;$height_note${length_error:+ stated fixture length and width off by $length_error and $width_error mm;} split: $split ($n scenes: $(head -c 60 <<< "$seeds")...), $frames frames each, renderer: $renderer${render_options:+, render options: ${render_options[*]}}"
for s in $seeds; do tail -n +2 "$work/detect_s$s/evaluation.csv"; done | sort -t, -k1,1 -k4,4g | awk -F, '
  { n[$1]++; if ($2 == "found") { e[$1, ++f[$1]] = $4; sum[$1] += $4 } else if ($2 == "missed") m[$1]++; else fp[$1]++ }
  END {
    printf "%-8s %7s %9s %8s %8s %8s %s\n", "class", "recall", "precision", "mean_mm", "p95_mm", "max_mm", "(found / missed / false)"
    for (c in n) {
      k = f[c] + 0; p95 = k ? e[c, int(0.95 * (k - 1)) + 1] : 0
      printf "%-8s %7.3f %9.3f %8.2f %8.2f %8.2f (%d / %d / %d)\n", c, k / (k + m[c]), k ? k / (k + fp[c]) : 0,
             k ? sum[c] / k : 0, p95, k ? e[c, k] : 0, k, m[c], fp[c]
    }
  }'
# Bolt sightings by kind (scene_parts.csv of each dataset: head up or down, stamped or plain).
for s in $seeds; do
  awk -F, 'NR == FNR { if (FNR > 1) kind[$1] = $3; next } FNR > 1 && $1 == "bolt" && $2 != "false" { print kind[$3] "," $2 }' \
    "$work/s$s/scene_parts.csv" "$work/detect_s$s/evaluation.csv"
done | awk -F, '{ n[$1]++; if ($2 == "found") f[$1]++ } END { printf "bolt recall by kind:"; for (k in n) printf " %s %.3f (%d of %d);", k, f[k] / n[k], f[k], n[k]; print "" }'
# Each scene is a run of its own: its first frame also pays the process's start (allocations,
# thread pools) and the full disparity band; the later frames are the steady state.
for first in 1 0; do
  for s in $seeds; do tail -n +2 "$work/detect_s$s/timing.csv" | awk -F, -v first=$first '(NR == 1) == first { print $NF }'; done |
    sort -g | awk -v what="$([ $first = 1 ] && echo "first frames" || echo "later frames")" '
      { t[++k] = $1 } END { if (k) printf "ms per frame, %s (total_ms of timing.csv, %d frames): median %.1f, p95 %.1f\n", what, k, t[int(0.5 * (k - 1)) + 1], t[int(0.95 * (k - 1)) + 1] }'
done
