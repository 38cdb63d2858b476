#!/usr/bin/env bash
# Installs every Debian package ntk_sac needs to build, test and benchmark (Debian 12, as root).
# Idempotent and non-interactive. Usage: scripts/install_deps.sh [--bench]  (--bench adds PyTorch)
set -euo pipefail
export DEBIAN_FRONTEND=noninteractive
packages=(
  # toolchain
  g++ make cmake git clang-format
  # linters of the scripts (scripts/test.sh)
  shellcheck pyflakes3
  # ROS 1 as Debian ships it (see docs/ros_on_debian.md)
  catkin catkin-lint ros-message-generation ros-message-runtime ros-std-msgs ros-rosgraph-msgs
  ros-sensor-msgs ros-geometry-msgs
  libroscpp-dev librosbag-dev librosbag-storage-dev librostest-dev python3-rostest
  libsensor-msgs-dev libgeometry-msgs-dev libstd-srvs-dev libtf2-ros-dev libtf2-msgs-dev
  libros-rosgraph-msgs-dev python3-roslaunch python3-rosservice python3-rostopic python3-rosnode
  python3-rosbag python3-rosgraph-msgs python3-sensor-msgs python3-std-srvs python3-tf2-msgs
  python3-geometry-msgs rosbash
  # core library (libqhull-dev: Debian's mujoco CMake config names its include directory)
  libeigen3-dev libmujoco-dev libqhull-dev libegl-dev libegl-mesa0 libgl-dev libpng-dev nlohmann-json3-dev
  libcli11-dev libyaml-cpp-dev libopenblas0-openmp
  # oneDNN: the convolutions' primitives
  libdnnl-dev
  # tests and benchmarks (clang, libclang-rt-14-dev: the libFuzzer targets of scripts/fuzz.sh)
  libgtest-dev libgmock-dev libbenchmark-dev clang libclang-rt-14-dev
  # the order of a start-up's system calls (test/cli/early_sigint.py)
  strace
  # studies: plots (scripts/plot_study.py) and GNU parallel for `ntk_sac study plan`
  python3-matplotlib parallel
  # the Slurm test: a one-node cluster of this machine (test/cli/test_slurm.sh)
  slurm-wlm munge
)
if [ "${1:-}" = "--bench" ]; then packages+=(python3-torch time); fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then echo "install_deps: all ${#packages[@]} packages present"; exit 0; fi
SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
