#!/usr/bin/env bash
# The main job on bundled data: builds on first use, then runs the offline detector on a bundled
# stereo dataset and scores it against the dataset's ground truth. Results go to out/detect/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" --target vfix >/dev/null
"$root/build/tools/vfix" detect "$root/data/datasets/table_a" --out "$root/out/detect" --evaluate "$@"
