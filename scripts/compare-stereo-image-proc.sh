#!/usr/bin/env bash
# vfix's camera side against ROS's own stereo_image_proc on the same bag, same machine, same run:
# how many 1292x964 stereo pairs per second each turns into its output when pairs come faster
# than either can take them (the bag played at 5x its 10 Hz, in a loop).
#   stereo_image_proc: block matching over the same disparity band vfix searches (its work
#     volume's 0.2-1.0 m), publishing /stereo/disparity, then also /stereo/points2;
#   vfix perception-node: the whole pipeline (rectification, disparity, cloud, table, height cut,
#     clusters, colour mark, tracking) to /vfix/parts.
# Prints each rate (rostopic hz) and vfix's own per-pair time. Usage:
#   ./scripts/compare-stereo-image-proc.sh [SECONDS per measurement, default 20]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-20}
"$root/scripts/build.sh" --target vfix >/dev/null
# The peer: Debian's ros-stereo-image-proc, installed here on first use (not needed by the tests).
peer=(ros-stereo-image-proc libstereo-image-proc-dev python3-stereo-msgs)
for p in "${peer[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    sudo=(); [ "$(id -u)" -ne 0 ] && sudo=(sudo)
    "${sudo[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${peer[@]}"
    break
  fi
done

work=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  sleep 1
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
[ -n "${KEEP:-}" ] && trap - EXIT
vfix="$root/build/tools/vfix"
echo "compare: rendering a 10-frame 1292x964 bag"
"$vfix" render-dataset --out "$work/seq" --frames 10 --seed 11 --bag "$work/seq.bag" >/dev/null 2>&1

port=$((20000 + RANDOM % 20000))
export ROS_MASTER_URI=http://127.0.0.1:$port ROS_IP=127.0.0.1 ROS_HOME=$work/ros
# pluginlib finds the nodelets through package.xml files; Debian ships none for nodelet itself.
mkdir -p "$work/packages/nodelet"
cat >"$work/packages/nodelet/package.xml" <<'EOF'
<?xml version="1.0"?>
<package format="2"><name>nodelet</name><version>1.10.2</version><description>nodelet</description>
<maintainer email="none@example.com">none</maintainer><license>BSD</license></package>
EOF
export ROS_PACKAGE_PATH=$work/packages:/usr/share
export PYTHONPATH=$root/build/ros/gen/python${PYTHONPATH:+:$PYTHONPATH}  # vfix_msgs, for rostopic
roscore -p "$port" >"$work/roscore.log" 2>&1 &
pids+=($!)
for _ in $(seq 1 40); do rosnode list >/dev/null 2>&1 && break; sleep 0.5; done

# The same disparity band as vfix: f*B / [1.0, 0.2] m, from the bag's calibration.
read -r min_d range_d < <(/usr/bin/python3 - "$work/seq/calib/right.yaml" <<'EOF'
import math, sys, yaml
P = yaml.safe_load(open(sys.argv[1]))["projection_matrix"]["data"]
fB = -P[3]
lo = int(math.floor(fB / 1.0)); hi = int(math.ceil(fB / 0.2))
print(lo, 16 * math.ceil((hi - lo) / 16))
EOF
)
echo "compare: disparity band from $min_d over $range_d pixels (0.2-1.0 m)"
rosparam set /stereo/stereo_image_proc/min_disparity "$min_d"
rosparam set /stereo/stereo_image_proc/disparity_range "$range_d"
rosparam set /stereo/stereo_image_proc/stereo_algorithm 0

rosbag play -q -l -r 5 "$work/seq.bag" >"$work/play.log" 2>&1 &
pids+=($!)
sleep 3

rate() {  # topic -> the mean rate rostopic hz reports over $seconds
  { timeout "$seconds" rostopic hz "$1" 2>/dev/null || true; } | awk '/average rate/ {r = $3} END {print (r == "" ? 0 : r)}'
}

/usr/lib/stereo_image_proc/stereo_image_proc __ns:=/stereo >"$work/sip.log" 2>&1 &
sip=$!
pids+=($sip)
sleep 3
disparity=$(rate /stereo/disparity)
timeout "$seconds" rostopic hz /stereo/disparity >/dev/null 2>&1 &
points=$(rate /stereo/points2)
kill -INT "$sip"
sleep 2

"$vfix" perception-node --task "$root/data/tasks/pick_and_place.yaml" >"$work/node.log" 2>&1 &
node=$!
pids+=($node)
sleep 3
parts=$(rate /vfix/parts)
kill -INT "$node"
wait "$node" || true
echo "compare: 1292x964 pairs offered at 50 per second, $seconds s per measurement, this machine:"
echo "  stereo_image_proc  /stereo/disparity         ${disparity} Hz (block matching only)"
echo "  stereo_image_proc  /stereo/points2           ${points} Hz (with /stereo/disparity also subscribed)"
echo "  vfix               /vfix/parts               ${parts} Hz (the whole pipeline)"
echo "  vfix perception-node: $(grep 'perception-node:' "$work/node.log" | tail -1 | sed 's/^perception-node: //')"
