#!/usr/bin/env bash
# Both learning curves of a run directory side by side: the step, then the mean evaluation
# return of sac_pretrained/eval.csv and of sac_random/eval.csv. Used by experiment.sh and
# experiment_ros.sh. Usage: scripts/print_curves.sh RUN_DIR
set -euo pipefail
run_dir=$1
printf '%8s %12s %12s\n' step pretrained random
paste -d, <(tail -n +2 "$run_dir/sac_pretrained/eval.csv" | cut -d, -f1,2) \
          <(tail -n +2 "$run_dir/sac_random/eval.csv" | cut -d, -f2) \
  | awk -F, '{ printf "%8d %12.1f %12.1f\n", $1, $2, $3 }'
