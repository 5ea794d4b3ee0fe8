#!/usr/bin/env bash
# The Debian ROS 1 packages dnnctl_node and its tests need (roscore, roscpp, the message
# packages, rospy and rosbag for the test's players and recorders), installed with apt when
# missing. Called by scripts/test.sh and scripts/build-ros.sh; run it alone as
#   bash scripts/ros-deps.sh
# A machine without apt (or without these packages in its sources) stops here with a message
# saying what is missing: the ROS tests are part of the test command, never skipped silently.
set -euo pipefail

PACKAGES=(ros-core libroscpp-dev librosconsole-dev libstd-msgs-dev libstd-srvs-dev
  libgeometry-msgs-dev libnav-msgs-dev libdiagnostic-msgs-dev
  python3-rospy python3-rosbag python3-geometry-msgs python3-nav-msgs python3-std-msgs
  python3-std-srvs python3-diagnostic-msgs g++ pkg-config)

missing=()
for p in "${PACKAGES[@]}"; do
  [ "$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null)" = "install ok installed" ] || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null; then
  echo "ros-deps.sh: ROS 1 is needed for dnnctl_node and its tests, and apt-get is not here." >&2
  echo "  missing Debian packages: ${missing[*]}" >&2
  echo "  install them (Debian 12 'bookworm' ships ROS 1 Noetic's core as these packages)." >&2
  exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "== installing ROS 1 from Debian (apt-get install ${missing[*]})"
if ! { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"; }; then
  echo "ros-deps.sh: apt-get could not install: ${missing[*]}" >&2
  echo "  dnnctl_node needs Debian's ROS 1 packages (bookworm main: ros-core, libroscpp-dev, ...)." >&2
  exit 1
fi
