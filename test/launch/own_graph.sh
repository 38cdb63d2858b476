# shellcheck shell=bash
# Sourced by the launch tests (test/launch/*_ends.sh): the workspace's environment, a scratch
# directory $work removed on exit, and a master of the test's own on a free port ($port and
# ROS_MASTER_URI; `roslaunch -p "$port"` starts it), so that no other graph is disturbed.
# Usage: source own_graph.sh DEVEL_PREFIX NAME
export PATH=/usr/bin:$PATH ROS_HOSTNAME=localhost
# shellcheck disable=SC1091
source "$1/setup.bash"
set -u
work=$(mktemp -d "/tmp/ntk_sac_$2.XXXXXX")
trap 'rm -rf "$work"' EXIT
export ROS_HOME=${ROS_HOME:-$work/ros_home}
port=$(/usr/bin/python3 -c \
  'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://localhost:$port
