#!/usr/bin/env bash
# The first command of the README: installs the Debian packages ntk_sac needs, builds it in
# Release, and runs the main job on a small default (scripts/experiment.sh: collect random-policy
# experience, pretrain a critic, compare SAC from the pretrained and from a random critic).
# Usage (as root on Debian 12): scripts/setup.sh [experiment.sh options]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
"$repo/scripts/install_deps.sh"
"$repo/scripts/build.sh"
"$repo/scripts/experiment.sh" "$@"
