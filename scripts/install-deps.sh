#!/usr/bin/env bash
# Installs the Debian packages icgvins-rs builds and tests against. Idempotent: packages already present
# are not fetched again, and apt-get update runs only when something is missing.
#   scripts/install-deps.sh [GROUP ...]   groups: core (Ceres, Eigen, glog, OpenCV and the clang the
#                                         opencv crate's bindings need; the default), ros (Debian's
#                                         ROS 1 tools and messages), all
set -euo pipefail
groups=("${@:-core}")
core=(pkg-config g++ libceres-dev libeigen3-dev libgoogle-glog-dev libgflags-dev clang libclang-dev libopencv-dev
      ros-std-msgs ros-sensor-msgs ros-geometry-msgs ros-nav-msgs ros-tf2-msgs)
ros=(ros-std-msgs ros-sensor-msgs ros-geometry-msgs ros-nav-msgs python3-rosmaster python3-roslaunch
     python3-rosbag python3-rostopic python3-rospy rosbash python3-sensor-msgs python3-geometry-msgs
     python3-nav-msgs python3-tf2-msgs)
want=()
for group in "${groups[@]}"; do
  case "$group" in
    core) want+=("${core[@]}") ;;
    ros) want+=("${ros[@]}") ;;
    all) want+=("${core[@]}" "${ros[@]}") ;;
    *) echo "install-deps.sh: unknown group '$group' (use core, ros or all)" >&2; exit 2 ;;
  esac
done
missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then echo "install-deps: all ${#want[@]} packages present"; exit 0; fi
SUDO=""; [[ $(id -u) -eq 0 ]] || SUDO=sudo
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install-deps: done"
