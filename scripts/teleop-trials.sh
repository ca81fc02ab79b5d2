#!/usr/bin/env bash
# The paired comparison with and without fixtures on one seed split of data/trials/seeds.txt:
#   scripts/teleop-trials.sh tuning|held_out|fresh [OUT_DIR] [more vfix teleop options...]
# Resumable: run it again with the same OUT_DIR to go on where it stopped. Each trial costs
# 20-90 s here (with fixtures the cameras are rendered and perception runs).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
split=${1:-}
if [ "$split" != tuning ] && [ "$split" != held_out ] && [ "$split" != fresh ]; then
  echo "usage: $0 tuning|held_out|fresh [OUT_DIR] [vfix teleop options]" >&2
  exit 1
fi
shift
out=${1:-$root/out/trials-$split}
[ $# -gt 0 ] && shift
read -r first count < <(awk -v s="$split" '$1 == s { print $2, $3 }' "$root/data/trials/seeds.txt")
"$root/scripts/build.sh" --target vfix >/dev/null
echo "split $split: seeds $first..$((first + count - 1)), output in $out" >&2
exec "$root/build/tools/vfix" teleop --sim --lockstep --trials "$count" --seed "$first" --no-plots --out "$out" "$@"
