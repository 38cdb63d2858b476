#!/usr/bin/env bash
# ctest `multi_seed_ends`: `roslaunch ntk_sac multi_seed.launch` on a tiny setting ends by itself
# once both agents are done, with both runs finished and every statistics bag closed (no
# .bag.active left). A relative run_dir lands in the directory roslaunch was started in.
# Usage: multi_seed_ends.sh DEVEL_PREFIX
set -eo pipefail
# shellcheck source-path=SCRIPTDIR source=own_graph.sh
source "$(dirname "$0")/own_graph.sh" "$1" multi_seed_ends
cd "$work"
start=$(date +%s)
status=0
timeout -s INT -k 20 150 roslaunch -p "$port" ntk_sac multi_seed.launch run_dir:=runs/ms steps:=1200 \
  num_seed_steps:=1000 eval_every:=1000 eval_episodes:=1 hidden:='[16, 16]' batch:=16 \
  >"$work/launch.log" 2>&1 || status=$?
elapsed=$(($(date +%s) - start))
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
if [ $status -eq 124 ] || [ $status -eq 137 ]; then
  fail "multi_seed.launch did not end by itself within 150 s"
fi
grep -q "every agent has ended (all runs done)" "$work/launch.log" ||
  fail "wait_for_agents did not report both runs done"
for seed in seed1 seed2; do
  dir=$work/runs/ms/$seed
  /usr/bin/python3 - "$dir/checkpoint.safetensors" <<'EOF' || fail "$seed: run not done ($dir)"
import json, struct, sys
with open(sys.argv[1], "rb") as f:
    (n,) = struct.unpack("<Q", f.read(8))
    sys.exit(0 if json.loads(f.read(n))["__metadata__"]["loop.done"] == "1" else 1)
EOF
  [ -s "$dir/eval.csv" ] || fail "$seed: no eval.csv"
  bags=("$dir"/stats_*.bag)
  [ -f "${bags[0]}" ] || fail "$seed: no closed stats bag"
  for bag in "${bags[@]}"; do
    [ -f "$bag" ] && { rosbag info "$bag" >/dev/null || fail "$seed: rosbag info fails on $bag"; }
  done
done
active=$(find "$work" -name '*.bag.active')
[ -z "$active" ] || fail "bags left open: $active"
[ -d "$ROS_HOME/runs" ] && fail "a relative run_dir landed under ROS_HOME"
if [ $failures -ne 0 ]; then
  echo "--- roslaunch exit $status after ${elapsed}s, the end of its output:"
  tail -n 60 "$work/launch.log"
  exit 1
fi
echo "multi_seed.launch ended by itself in ${elapsed}s (roslaunch exit $status):" \
  "both runs done, bags closed"
