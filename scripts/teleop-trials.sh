#!/usr/bin/env bash
# The paired comparison with and without fixtures on one seed split of data/trials/seeds.txt:
#   scripts/teleop-trials.sh tuning|held_out|fresh|fresh2 [OUT_DIR] [more vfix teleop options...]
# Resumable: run it again with the same OUT_DIR to go on where it stopped. Each trial costs
# 20-90 s here (with fixtures the cameras are rendered and perception runs).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
split=${1:-}
splits=$(awk '!/^#/ && NF == 3 { printf "%s%s", sep, $1; sep = "|" }' "$root/data/trials/seeds.txt")
if [ -z "$split" ] || ! grep -qx "$split" <<< "${splits//|/$'\n'}"; then
  echo "usage: $0 $splits [OUT_DIR] [vfix teleop options] (the splits of data/trials/seeds.txt)" >&2
  exit 1
fi
shift
out=${1:-$root/out/trials-$split}
[ $# -gt 0 ] && shift
read -r first count < <(awk -v s="$split" '$1 == s { print $2, $3 }' "$root/data/trials/seeds.txt")
"$root/scripts/build.sh" --target vfix >/dev/null
echo "split $split: seeds $first..$((first + count - 1)), output in $out" >&2
exec "$root/build/tools/vfix" teleop --sim --lockstep --trials "$count" --seed "$first" --no-plots --out "$out" "$@"
