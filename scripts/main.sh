#!/usr/bin/env bash
# The main job on bundled data: builds on first use, then prints the guidance force map of the
# bundled demo scene in both task phases.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/build.sh" --target vfix >/dev/null
"$root/build/tools/vfix" force --parts "$root/data/demo/parts.csv" --task "$root/data/tasks/default.yaml" --map "$@"
