#!/usr/bin/env bash
# A study as a Slurm job array: one array task per run of `ntk_sac study plan`.
#   ntk_sac study plan study.yaml --dir /shared/study > /shared/study/plan.txt
#   sbatch --array=1-$(wc -l < /shared/study/plan.txt) scripts/slurm_study.sh /shared/study/plan.txt
# Every node needs the package built at the same path and the study directory on a shared file
# system. A task that is cancelled or fails can be submitted again: its run resumes.
#SBATCH --job-name=ntk_sac_study
#SBATCH --cpus-per-task=1
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
plan=${1:?usage: sbatch --array=1-N slurm_study.sh PLAN}
command=$(sed -n "${SLURM_ARRAY_TASK_ID:?not inside a Slurm array}p" "$plan")
[ -n "$command" ] || { echo "slurm_study.sh: no line ${SLURM_ARRAY_TASK_ID} in $plan" >&2; exit 2; }
echo "array task ${SLURM_ARRAY_TASK_ID}: $command"
exec bash -c "$command"
