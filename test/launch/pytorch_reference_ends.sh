#!/usr/bin/env bash
# ctests `pytorch_reference_ends` and `pytorch_reference_pixels_ends`: `roslaunch ntk_sac
# pytorch_reference.launch` (state) or `pytorch_reference_pixels.launch` (pixels: the camera's
# 16x16 frames at action repeat 8, tiny networks, sim.yaml's 1 s resend period) with a step
# budget that ends inside an episode ends by itself, with the evaluations after the episodes in
# which the step count passed a multiple of eval_every and at the end, as `ntk_sac train` writes
# them. It runs three times on the same out: a first launch stops at a shorter budget; the second,
# with the whole budget, is stopped by SIGINT (roslaunch's stop, Ctrl-C) part way and saves on
# shutdown; the third resumes from that save and ends (check_learner_state.py first checks that a
# saved learner restores it exactly). State: 1500 steps in episodes of 1000 (evaluations at 1000
# and, the episode cut, 1500), then 3500, interrupted past 1700, evaluations at 2500 and 3500;
# pixels: 300 steps in episodes of 125 (at 125, 250, 300), then 550, interrupted past 330, at 425
# and 550. The resumed run's first episode ends where the interrupted one would have: later
# evaluations fall on the steps of a run never interrupted. Skipped (exit 77) when PyTorch
# (python3-torch) is not installed.
# Usage: pytorch_reference_ends.sh DEVEL_PREFIX [state|pixels]
set -eo pipefail
mode=${2:-state}
if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: PyTorch is not installed (scripts/install_deps.sh --bench installs python3-torch)"
  exit 77
fi
# shellcheck source-path=SCRIPTDIR source=own_graph.sh
source "$(dirname "$0")/own_graph.sh" "$1" pytorch_reference_ends
cd "$work"
start=$(date +%s)
if [ "$mode" = pixels ]; then
  launch=(pytorch_reference_pixels.launch action_repeat:=8 image_size:=16 feature_dim:=8
    num_seed_steps:=100 eval_every:=125 hidden:='[16]' batch:=8 threads:=1 resend_period:=1)
  first=300 steps=550 interrupt_at=330 evaluations=125,250,300,425,550
else
  launch=(pytorch_reference.launch num_seed_steps:=1000 eval_every:=1000 hidden:='[16, 16]'
    batch:=16)
  first=1500 steps=3500 interrupt_at=1700 evaluations=1000,1500,2500,3500
fi
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }
/usr/bin/python3 "$(dirname "$0")/check_learner_state.py" "$(dirname "$0")/../../scripts" "$mode" ||
  fail "the saved learner does not restore it exactly"
launch_to() {  # BUDGET LOG: one launch that must end by itself
  status=0
  timeout -s INT -k 20 240 roslaunch -p "$port" ntk_sac "${launch[@]}" steps:="$1" \
    task:=cartpole_balance eval_episodes:=1 out:=out >"$2" 2>&1 || status=$?
  if [ $status -eq 124 ] || [ $status -eq 137 ]; then
    fail "${launch[0]} steps:=$1 did not end by itself within 240 s"
  fi
}
launch_to $first "$work/launch_first.log"
# The whole budget, stopped by SIGINT once a progress line says the step is past interrupt_at.
roslaunch -p "$port" ntk_sac "${launch[@]}" steps:="$steps" task:=cartpole_balance \
  eval_episodes:=1 out:=out progress_seconds:=0.2 >"$work/launch_interrupted.log" 2>&1 &
pid=$!
for _ in $(seq 1 1200); do
  at=$(sed -n 's/.*pytorch_sac_agent: step \([0-9]*\) of.*/\1/p' "$work/launch_interrupted.log" | tail -n 1)
  [ -n "$at" ] && [ "$at" -ge $interrupt_at ] && break
  kill -0 $pid 2>/dev/null || break
  sleep 0.1
done
kill -INT $pid 2>/dev/null
wait $pid || true
saved=$(sed -n 's/.*pytorch_sac_agent: saved at step \([0-9]*\) on shutdown.*/\1/p' \
  "$work/launch_interrupted.log")
if [ -z "$saved" ] || [ "$saved" -le $first ] || [ "$saved" -ge $steps ]; then
  fail "SIGINT past step $interrupt_at: no save on shutdown between $first and $steps (${saved:-none})"
  saved=none
fi
launch_to $steps "$work/launch_$steps.log"
elapsed=$(($(date +%s) - start))
grep -q "resumed at step $saved " "$work/launch_$steps.log" ||
  fail "the third launch did not resume at step $saved, where the SIGINT saved"
/usr/bin/python3 - "$work/out/eval.csv" "$evaluations" <<'PY' || fail "eval.csv is not the evaluations at steps $evaluations"
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("eval.csv:", [(r["step"], r["mean_return"]) for r in rows])
sys.exit(0 if [r["step"] for r in rows] == sys.argv[2].split(",")
         and all(math.isfinite(float(r["mean_return"])) for r in rows) else 1)
PY
if [ $failures -ne 0 ]; then
  echo "--- roslaunch exit $status after ${elapsed}s, the end of its output:"
  tail -n 40 "$work/launch_first.log" "$work/launch_interrupted.log" "$work/launch_$steps.log"
  exit 1
fi
echo "${launch[0]} ended by itself, saved at step $saved on SIGINT, resumed there and ended, in ${elapsed}s with evaluations at $evaluations (roslaunch exit $status)"
