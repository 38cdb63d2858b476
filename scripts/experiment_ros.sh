#!/usr/bin/env bash
# The main job under ROS (what scripts/setup.sh runs after the build): one
#   roslaunch ntk_sac experiment.launch run_dir:=runs/<task>_<time>
# on the launch file's small default (cartpole_swingup, 20 random episodes, 256x256 Tanh critic,
# 100 pretraining epochs at lr 1e-8, 15k SAC steps per run), then the two learning curves side by
# side (and as learning_curves.png, with the NTK during training) and where the heatmaps and bags
# are. roslaunch starts its own master, on a free port so
# that it never joins another user's roscore. Extra arguments go to roslaunch, e.g.
#   scripts/experiment_ros.sh steps:=30000 episodes:=20 task:=cartpole_balance
# The same pipeline without ROS is scripts/experiment.sh.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
ws=${NTK_SAC_WS:-$repo/build/ws}
# Debian's ROS: /usr/bin first (docs/ros_on_debian.md), a resolvable host name, logs in the ws.
export PATH=/usr/bin:$PATH
export ROS_HOSTNAME=localhost
export ROS_HOME=${ROS_HOME:-$ws/ros_home}
[ -f "$ws/devel/setup.bash" ] || { echo "experiment_ros.sh: $ws not built (scripts/build.sh)" >&2; exit 1; }
set +u  # catkin's setup scripts read unset variables
# shellcheck disable=SC1091
source "$ws/devel/setup.bash"
set -u

task=cartpole_swingup run_dir=""
for a in "$@"; do
  case "$a" in
    task:=*) task=${a#task:=} ;;
    run_dir:=*) run_dir=${a#run_dir:=} ;;
  esac
done
if [ -z "$run_dir" ]; then
  run_dir=$repo/runs/${task}_$(date +%Y%m%d_%H%M%S)
  set -- "$@" "run_dir:=$run_dir"
fi
mkdir -p "$run_dir"
port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("localhost", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://localhost:$port

echo "== roslaunch ntk_sac experiment.launch $* (master on port $port)"
start=$(date +%s)
roslaunch -p "$port" ntk_sac experiment.launch "$@" 2>&1 | tee "$run_dir/roslaunch.log"
echo "== wall time: $(($(date +%s) - start)) s; roslaunch output in $run_dir/roslaunch.log"

summary=$run_dir/summary.yaml
if ! grep -q '^done: true' "$summary" 2>/dev/null; then
  echo "experiment_ros.sh: the pipeline did not finish (see $run_dir/roslaunch.log, $summary)" >&2
  exit 1
fi
echo "== NTK of head 1 on the probe pairs (mean |off-diagonal| / mean diagonal: smaller = stronger diagonal)"
grep -E '^  ntk_(before|after):' "$summary"
echo "== learning curves (mean eval return; both runs start from critic_init.safetensors)"
"$(dirname "$0")/print_curves.sh" "$run_dir"
/usr/bin/python3 "$(dirname "$0")/plot_runs.py" "$run_dir"
echo "== heatmaps: $run_dir/ntk_before_after.png (before | after)"
echo "== bags (rosbag info / rosbag play):"
find "$run_dir" -name '*.bag' | sort | sed 's/^/   /'
echo "== one seed proves nothing: these two curves are one draw each. To see whether pretraining"
echo "   helps, and by how much, compare over seeds with confidence intervals (docs/studies.md):"
echo "   ntk_sac study run docs/results/study/fig2_cartpole_swingup/study.yaml --dir runs/fig2 --jobs 2"
echo "   ntk_sac study report runs/fig2"
echo "== done: $run_dir"
