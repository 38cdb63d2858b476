#!/usr/bin/env bash
# ctests `pytorch_reference_ends` and `pytorch_reference_pixels_ends`: `roslaunch ntk_sac
# pytorch_reference.launch` (state) or `pytorch_reference_pixels.launch` (pixels: the camera's
# 16x16 frames at action repeat 8, tiny networks, sim.yaml's 1 s resend period) with a step
# budget that ends inside an episode ends by itself, with the evaluations after the episodes in
# which the step count passed a multiple of eval_every and at the end, as `ntk_sac train` writes
# them. It runs twice on the same out: a first launch stops at a shorter budget, and the second
# resumes from the learner saved after its last evaluation (check_learner_state.py first checks
# that a saved learner restores it exactly). State: 1000 then 1500 steps in episodes of 1000,
# evaluations at 1000 and 1500; pixels: 250 then 300 steps in episodes of 125, at 125, 250 and
# 300. Skipped (exit 77) when PyTorch (python3-torch) is not installed.
# Usage: pytorch_reference_ends.sh DEVEL_PREFIX [state|pixels]
set -eo pipefail
devel=$1
mode=${2:-state}
export PATH=/usr/bin:$PATH ROS_HOSTNAME=localhost
if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: PyTorch is not installed (scripts/install_deps.sh --bench installs python3-torch)"
  exit 77
fi
# shellcheck disable=SC1091
source "$devel/setup.bash"
set -u
work=$(mktemp -d /tmp/ntk_sac_pytorch_reference_ends.XXXXXX)
trap 'rm -rf "$work"' EXIT
export ROS_HOME=${ROS_HOME:-$work/ros_home}
# A master of its own on a free port (roslaunch starts it), so that no other graph is disturbed.
port=$(/usr/bin/python3 -c \
  'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://localhost:$port

cd "$work"
start=$(date +%s)
if [ "$mode" = pixels ]; then
  launch=(pytorch_reference_pixels.launch action_repeat:=8 image_size:=16 feature_dim:=8
    num_seed_steps:=100 eval_every:=125 hidden:='[16]' batch:=8 threads:=1 resend_period:=1)
  first=250 steps=300 evaluations=125,250,300
else
  launch=(pytorch_reference.launch num_seed_steps:=1000 eval_every:=1000 hidden:='[16, 16]'
    batch:=16)
  first=1000 steps=1500 evaluations=1000,1500
fi
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
/usr/bin/python3 "$(dirname "$0")/check_learner_state.py" "$(dirname "$0")/../../scripts" "$mode" ||
  fail "the saved learner does not restore it exactly"
for budget in $first $steps; do
  status=0
  timeout -s INT -k 20 240 roslaunch -p "$port" ntk_sac "${launch[@]}" steps:="$budget" \
    task:=cartpole_balance eval_episodes:=1 out:=out >"$work/launch_$budget.log" 2>&1 || status=$?
  if [ $status -eq 124 ] || [ $status -eq 137 ]; then
    fail "${launch[0]} steps:=$budget did not end by itself within 240 s"
  fi
done
elapsed=$(($(date +%s) - start))
grep -q "resumed at step $first " "$work/launch_$steps.log" ||
  fail "the second launch did not resume at step $first"
/usr/bin/python3 - "$work/out/eval.csv" "$evaluations" <<'PY' || fail "eval.csv is not the evaluations at steps $evaluations"
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("eval.csv:", [(r["step"], r["mean_return"]) for r in rows])
sys.exit(0 if [r["step"] for r in rows] == sys.argv[2].split(",")
         and all(math.isfinite(float(r["mean_return"])) for r in rows) else 1)
PY
if [ $failures -ne 0 ]; then
  echo "--- roslaunch exit $status after ${elapsed}s, the end of its output:"
  tail -n 40 "$work/launch_$first.log" "$work/launch_$steps.log"
  exit 1
fi
echo "${launch[0]} ended by itself twice, resumed at step $first, in ${elapsed}s with evaluations at $evaluations (roslaunch exit $status)"
