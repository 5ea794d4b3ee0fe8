#!/usr/bin/env bash
# Builds the ROS 1 nodes under ros/ against Debian's ROS packages (scripts/ros-deps.sh
# installs them) and the C library in target/release (built by cargo first):
#   bash scripts/build-ros.sh     ->  target/ros/dnnctl_node, target/ros/dnnctl_sim_node
# g++ and pkg-config only: the nodes are two programs, no catkin workspace needed.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/ros-deps.sh
# cargo test leaves the static library in target/release/deps, cargo build in
# target/release: the newer of the two.
LIB=$(ls -t target/release/deps/libdnnctl_ffi.a target/release/libdnnctl_ffi.a 2>/dev/null | head -n 1 || true)
if [ -z "$LIB" ]; then
  echo "build-ros.sh: libdnnctl_ffi.a is missing: build the workspace first (scripts/test.sh does)" >&2
  exit 1
fi
PKGS="roscpp std_msgs std_srvs geometry_msgs nav_msgs diagnostic_msgs rosgraph_msgs"
if ! pkg-config --exists $PKGS; then
  echo "build-ros.sh: pkg-config does not find the ROS 1 packages ($PKGS): run scripts/ros-deps.sh" >&2
  exit 1
fi
mkdir -p target/ros
# Up to date: both programs newer than every source, the header and the library.
newest=$(ls -t ros/*/src/* crates/dnnctl-ffi/include/dnnctl.h "$LIB" scripts/build-ros.sh | head -n 1)
if [ target/ros/dnnctl_node -nt "$newest" ] && [ target/ros/dnnctl_sim_node -nt "$newest" ] && [ -f target/ros/package.xml ]; then
  echo "target/ros/dnnctl_node and dnnctl_sim_node are up to date"
  exit 0
fi
CXXFLAGS="-std=c++17 -O2 -Wall -Wextra -Werror -Icrates/dnnctl-ffi/include"
LIBS="$LIB $(pkg-config --libs $PKGS) -lpthread -ldl -lm"
# shellcheck disable=SC2086
g++ $CXXFLAGS $(pkg-config --cflags $PKGS) -o target/ros/dnnctl_node \
  ros/dnnctl_node/src/ros1_node.cpp ros/dnnctl_node/src/control_loop.cpp $LIBS
# shellcheck disable=SC2086
g++ $CXXFLAGS $(pkg-config --cflags $PKGS) -o target/ros/dnnctl_sim_node \
  -Iros/dnnctl_node/src ros/dnnctl_sim_node/src/sim_node.cpp $LIBS
# A ROS package around the two programs, so that roslaunch finds them (ros/launch/*.launch:
# ROS_PACKAGE_PATH=$PWD/target/ros:$ROS_PACKAGE_PATH roslaunch ros/launch/sim.launch ...).
cat >target/ros/package.xml <<'XML'
<?xml version="1.0"?>
<package format="2">
  <name>dnnctl_ros</name>
  <version>0.1.0</version>
  <description>dnnctl_node and dnnctl_sim_node, built by scripts/build-ros.sh</description>
  <maintainer email="dnnctl@example.invalid">dnnctl</maintainer>
  <license>MIT OR Apache-2.0</license>
</package>
XML
echo "built target/ros/dnnctl_node and target/ros/dnnctl_sim_node"
echo "for roslaunch: export ROS_PACKAGE_PATH=$PWD/target/ros:\${ROS_PACKAGE_PATH:-}"
