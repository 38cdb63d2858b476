#!/usr/bin/env bash
# Runs the whole test suite: checks the formatting (clang-format) and the shell and Python scripts
# (shellcheck, pyflakes), builds everything (Release) with the tests, checks the package with
# catkin_lint, then runs every gtest and rostest through ctest. Exits non-zero on any failure; the
# last line is ctest's summary. Needs the packages of scripts/install_deps.sh.
# Usage: scripts/test.sh [--sanitize [--gtests]]
#   --sanitize  the tests built with AddressSanitizer and UndefinedBehaviorSanitizer
#               (scripts/build.sh --sanitize; build/ws_asan), without the format and lint checks:
#               any sanitizer report fails its test (leaks included)
#   --gtests [LIST]  with --sanitize: only the unit gtests, or only those of LIST (comma-separated,
#               e.g. test_support,test_nn: what CI runs under the sanitizers, for time)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
export PATH=/usr/bin:$PATH
# rostest's master must be reachable by name, and logs stay out of ~/.ros (docs/ros_on_debian.md).
# A ROS_MASTER_URI already set picks the rostests' port (several suites on one machine).
export ROS_HOSTNAME=localhost ROS_MASTER_URI=${ROS_MASTER_URI:-http://localhost:11311}

if [ "${1:-}" = --sanitize ]; then
  gtests=(test_support test_nn test_tasks test_sac test_pretrain test_study test_bag)
  targets=(all tests)
  ctest_args=()
  if [ "${2:-}" = --gtests ]; then
    if [ -n "${3:-}" ]; then
      IFS=, read -r -a chosen <<<"$3"
      for g in "${chosen[@]}"; do
        [[ " ${gtests[*]} " == *" $g "* ]] || { echo "test.sh: unknown gtest '$g' (known: ${gtests[*]})" >&2; exit 2; }
      done
      gtests=("${chosen[@]}")
    fi
    targets=("${gtests[@]}")
    ctest_args=(-R "^_ctest_ntk_sac_gtest_($(IFS='|'; echo "${gtests[*]}"))\$")
  fi
  export ROS_HOME=${ROS_HOME:-${ws}_asan/ros_home} ROS_LOG_DIR=${ROS_LOG_DIR:-${ws}_asan/ros_home/log}
  # allocator_may_return_null: the gtests of a failed allocation (a network too large for memory)
  # need malloc to fail as in Release, not ASAN to abort.
  export ASAN_OPTIONS=detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:allocator_may_return_null=1
  export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  export LSAN_OPTIONS=suppressions=$repo/test/sanitizer/lsan.supp:print_suppressions=0
  echo "== build (AddressSanitizer, UndefinedBehaviorSanitizer)"
  "$repo/scripts/build.sh" --sanitize "${targets[@]}"
  echo "== tests (AddressSanitizer, UndefinedBehaviorSanitizer)"
  cd "${ws}_asan/build"
  ctest --output-on-failure --timeout 1800 "${ctest_args[@]}"
  exit
fi
export ROS_HOME=${ROS_HOME:-$ws/ros_home} ROS_LOG_DIR=${ROS_LOG_DIR:-$ws/ros_home/log}

echo "== clang-format"
find "$repo"/{include,src,test,bench} \( -name '*.cpp' -o -name '*.h' \) -print0 |
  xargs -0 clang-format --dry-run -Werror

echo "== shellcheck, pyflakes"
find "$repo"/{scripts,test,bench} -name '*.sh' -print0 | xargs -0 shellcheck -x -S warning "$repo/.ci/run"
find "$repo"/{scripts,test,bench} -name '*.py' -print0 | xargs -0 pyflakes3

echo "== build"
"$repo/scripts/build.sh" all tests

echo "== catkin_lint"
catkin_lint --strict -W1 "$ws/src/ntk_sac"  # the workspace copy (links) carries the package's name

echo "== tests"
cd "$ws/build"
ctest --output-on-failure --timeout 900
