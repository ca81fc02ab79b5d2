#!/usr/bin/env bash
# A screenshot of RViz with data/rviz/vfix.rviz on a simulated session on ROS, as docs/ros.md
# shows it: roscore on a free port, `vfix teleop --sim --ros --lockstep`, RViz under Xvfb (Mesa's
# software OpenGL), the screen grabbed once the session's time reaches --at.
# Usage: scripts/rviz-screenshot.sh [--out FILE.png] [--seed N] [--at SECONDS]
# Installs rviz, xvfb, x11-apps (xwd) and imagemagick (convert) on first use (the tests need none).
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
vfix="${VFIX:-$here/build/tools/vfix}"
out="$here/docs/images/rviz_session.png" seed=2 at=5
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --at) at="$2"; shift 2 ;;
    -h|--help) sed -n 2,7p "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "rviz-screenshot: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -x "$vfix" ] || { echo "rviz-screenshot: $vfix not built (run scripts/build.sh)" >&2; exit 1; }
[[ "$at" =~ ^[0-9]+$ ]] || { echo "rviz-screenshot: --at $at: whole seconds of session time" >&2; exit 2; }
missing=()
for p in rviz xvfb x11-apps imagemagick; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "rviz-screenshot: installing ${missing[*]}" >&2
  sudo_=$([ "$(id -u)" = 0 ] || echo sudo)
  $sudo_ apt-get install -y "${missing[@]}" > /dev/null
fi

work="$(mktemp -d /tmp/vfix-rviz.XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT -- "-$p" 2> /dev/null || true; done
  sleep 1
  for p in "${pids[@]}"; do kill -KILL -- "-$p" 2> /dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
start() {  # start LOG COMMAND...: in a process group of its own
  local log="$1"; shift
  setsid "$@" > "$log" 2>&1 &
  pids+=($!)
  disown $!  # no job report when cleanup() stops it
}
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
display=":$((90 + port % 9))"
export ROS_MASTER_URI="http://127.0.0.1:$port" ROS_IP=127.0.0.1 ROS_HOME="$work/ros"
start "$work/roscore.log" roscore -p "$port"
start "$work/xvfb.log" Xvfb "$display" -screen 0 1600x900x24
for _ in $(seq 50); do rosnode list > /dev/null 2>&1 && break; sleep 0.2; done
echo "rviz-screenshot: session seed $seed, shot at t = $at s (work folder $work)" >&2
start "$work/teleop.log" "$vfix" teleop --sim --ros --lockstep --seed "$seed" --max-duration $((at + 2)) --no-plots \
  --out "$work/session"
sleep 2  # the session has set /use_sim_time: RViz follows its clock
DISPLAY="$display" LIBGL_ALWAYS_SOFTWARE=1 start "$work/rviz.log" rviz -d "$here/data/rviz/vfix.rviz"
until grep -q "t = $at s" "$work/teleop.log"; do
  if ! kill -0 "${pids[2]}" 2> /dev/null; then
    echo "rviz-screenshot: the session ended before t = $at s:" >&2
    tail -5 "$work/teleop.log" >&2
    exit 1
  fi
  sleep 0.5
done
sleep 3  # RViz draws what arrived (software GL: a few frames a second)
mkdir -p "$(dirname "$out")"
DISPLAY="$display" xwd -root -silent | convert xwd:- "$out"
echo "rviz-screenshot: $out ($(grep "t = $at s" "$work/teleop.log" | tail -1))"
