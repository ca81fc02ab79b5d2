#!/usr/bin/env bash
# Installs vfix's build and test dependencies from Debian 12 packages, idempotently:
# packages already present are skipped, so a second run costs a dpkg query and nothing else.
set -euo pipefail

packages=(
  build-essential cmake pkg-config clang-format clang libclang-rt-14-dev  # clang: the fuzz targets
  libeigen3-dev           # linear algebra everywhere
  libfcl-dev libccd-dev   # collision/distance geometry (constraints, tests against FCL)
  liboctomap-dev          # occupancy octree (constraints)
  libassimp-dev           # mesh I/O: STL, PLY, OBJ (constraints)
  libopencv-dev           # stereo, calibration, images (perception)
  libpcl-dev              # clouds, plane, clusters (perception)
  opencv-doc              # real test images: Middlebury Aloe, chessboard pairs
  libmujoco-dev libosmesa6-dev  # the simulated world, rendered offscreen without a display
  libyaml-cpp-dev         # task files
  libcli11-dev            # the vfix command line
  nlohmann-json3-dev      # summary.json of a teleoperation session
  libmodbus-dev           # the Robotiq gripper over Modbus TCP/RTU (drivers)
  libaravis-dev           # GigE Vision stereo cameras (drivers)
  libgtest-dev libgmock-dev libbenchmark-dev
  # ROS 1 (Debian's roscpp 1.15): bags, the perception node, the control side over topics (docs/ros.md)
  ros-core-dev librosbag-dev libtf2-dev libtf2-ros-dev libcv-bridge-dev libmessage-filters-dev
  libsensor-msgs-dev libstereo-msgs-dev libvisualization-msgs-dev libgeometry-msgs-dev libtf2-msgs-dev
  libdiagnostic-msgs-dev pluginlib-dev python3-genmsg python3-gencpp python3-genpy  # pluginlib: rosbag_storage needs it
  ros-core rosbash python3-rosbag python3-rostopic python3-sensor-msgs python3-tf2-msgs
  python3-geometry-msgs python3-visualization-msgs
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

sudo=()
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: not root and no sudo; install: ${missing[*]}" >&2; exit 1; }
  sudo=(sudo)
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo[@]}" apt-get update -qq
"${sudo[@]}" apt-get install -y --no-install-recommends "${missing[@]}"
