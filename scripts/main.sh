#!/usr/bin/env bash
# The main job: builds on first use (installing the dependencies), then runs the simulated
# teleoperation session of the paper's experiment, lock-stepped: a scripted operator on a
# simulated Omega 7 picks a bolt and puts it into the fixture while vfix generates the fixtures
# from the rendered stereo images. Results (log.csv, summary.json, plots/) go to out/teleop/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" --target vfix >/dev/null
"$root/build/tools/vfix" teleop --sim --lockstep --seed 2 --out "$root/out/teleop" "$@"
