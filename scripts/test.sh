#!/usr/bin/env bash
# Runs the whole test suite: checks the formatting (clang-format), builds everything (Release)
# with the tests, checks the package with catkin_lint, then runs every gtest and rostest through
# ctest. Exits non-zero on any failure; the last line is ctest's summary. Needs the packages of scripts/install_deps.sh.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
export PATH=/usr/bin:$PATH
# rostest's master must be reachable by name, and logs stay out of ~/.ros (docs/ros_on_debian.md).
# A ROS_MASTER_URI already set picks the rostests' port (several suites on one machine).
export ROS_HOSTNAME=localhost ROS_MASTER_URI=${ROS_MASTER_URI:-http://localhost:11311}
export ROS_HOME=${ROS_HOME:-$ws/ros_home} ROS_LOG_DIR=${ROS_LOG_DIR:-$ws/ros_home/log}

echo "== clang-format"
find "$repo"/{include,src,test,bench} -name '*.cpp' -o -name '*.h' | xargs clang-format --dry-run -Werror

echo "== build"
"$repo/scripts/build.sh" all tests

echo "== catkin_lint"
catkin_lint --strict -W1 "$ws/src/ntk_sac"  # the workspace copy (links) carries the package's name

echo "== tests"
cd "$ws/build"
ctest --output-on-failure --timeout 900
