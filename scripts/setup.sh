#!/usr/bin/env bash
# The first command of the README: installs the Debian packages ntk_sac needs, builds it in
# Release, and runs the main job on a small default: `roslaunch ntk_sac experiment.launch`
# through scripts/experiment_ros.sh (collect random-policy experience with the simulator node,
# pretrain a critic through the pretraining service, train SAC from the pretrained critic and
# from the same critic before pretraining, print both learning curves and where the NTK heatmaps
# are). Everything goes into runs/<task>_<time>/. scripts/experiment.sh is the same pipeline
# without ROS (the ntk_sac tool).
# Usage (as root on Debian 12): scripts/setup.sh [roslaunch arguments, e.g. steps:=30000]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
"$repo/scripts/install_deps.sh"
"$repo/scripts/build.sh"
"$repo/scripts/experiment_ros.sh" "$@"
