#!/usr/bin/env bash
# ctest `slurm`: a study as a Slurm job array on a one-node cluster of this machine. Starts munged,
# slurmctld and slurmd (Debian's munge and slurm-wlm, installed by scripts/install_deps.sh) with a
# configuration of its own in a temporary directory, submits `ntk_sac study plan` through
# scripts/slurm_study.sh with `sbatch --array --wait`, reports the study, and stops the daemons.
# Needs root (slurmd runs jobs as root here). Usage: test_slurm.sh path/to/ntk_sac REPOSITORY
set -uo pipefail
bin=${1:?usage: test_slurm.sh path/to/ntk_sac REPOSITORY}
repo=${2:?usage: test_slurm.sh path/to/ntk_sac REPOSITORY}
for program in munged slurmctld slurmd sbatch sinfo; do
  command -v $program >/dev/null || { echo "FAIL: $program not installed (scripts/install_deps.sh)" >&2; exit 1; }
done
[ "$(id -u)" -eq 0 ] || { echo "FAIL: needs root (slurmd)" >&2; exit 1; }
tmp=$(mktemp -d /tmp/ntk_sac_slurm_test.XXXXXX)
chmod 755 "$tmp"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null; done
  wait 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT

# munge: its own socket, the machine's key.
mkdir -p "$tmp/munge"
chown munge:munge "$tmp/munge"
runuser -u munge -- munged --foreground --socket="$tmp/munge/socket" --pid-file="$tmp/munge/pid" \
  --log-file="$tmp/munge/log" --seed-file="$tmp/munge/seed" >"$tmp/munge/out" 2>&1 &
pids+=($!)
host=$(hostname -s)
cat >"$tmp/slurm.conf" <<CONF
ClusterName=ntksac
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$tmp/munge/socket
CredType=cred/munge
StateSaveLocation=$tmp/state
SlurmdSpoolDir=$tmp/spool
SlurmctldPidFile=$tmp/slurmctld.pid
SlurmdPidFile=$tmp/slurmd.pid
SlurmctldLogFile=$tmp/slurmctld.log
SlurmdLogFile=$tmp/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$tmp/slurm.conf
mkdir -p "$tmp/state" "$tmp/spool"
sleep 1
slurmctld -D -i >"$tmp/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D >"$tmp/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 1 60); do
  sinfo -h -o %t 2>/dev/null | grep -q idle && break
  sleep 0.5
done
if ! sinfo -h -o %t 2>/dev/null | grep -q idle; then
  echo "FAIL: the one-node cluster did not come up" >&2
  tail -5 "$tmp/slurmctld.log" "$tmp/slurmd.log" "$tmp/munge/log" >&2
  exit 1
fi
echo "ok: one-node Slurm cluster up ($host)"

study=$repo/test/study/slurm_study.yaml
"$bin" study plan "$study" --dir "$tmp/study" >"$tmp/plan.txt" || { echo "FAIL: study plan" >&2; exit 1; }
n=$(wc -l <"$tmp/plan.txt")
if ! sbatch --wait --array=1-"$n" --chdir="$tmp" --output="$tmp/slurm-%A_%a.out" \
  "$repo/scripts/slurm_study.sh" "$tmp/plan.txt" >"$tmp/sbatch.out" 2>&1; then
  echo "FAIL: sbatch --array=1-$n --wait" >&2
  cat "$tmp/sbatch.out" "$tmp"/slurm-*.out >&2 2>/dev/null
  exit 1
fi
echo "ok: $(head -1 "$tmp/sbatch.out"), $n array tasks finished"
done_runs=$(ls "$tmp"/study/cartpole_balance/random_init/seed*/done 2>/dev/null | wc -l)
[ "$done_runs" -eq "$n" ] || { echo "FAIL: $done_runs of $n runs done" >&2; exit 1; }
"$bin" study report "$tmp/study" >"$tmp/report.out" 2>&1 || { echo "FAIL: study report" >&2; cat "$tmp/report.out" >&2; exit 1; }
[ -s "$tmp/study/report/cartpole_balance.png" ] || { echo "FAIL: no plot" >&2; exit 1; }
grep -q "| random_init | 2 |" "$tmp/study/report/summary.md" || { echo "FAIL: summary" >&2; exit 1; }
echo "slurm: all passed (2 runs as a job array, reported)"
