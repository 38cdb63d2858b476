#!/usr/bin/env bash
# ctest `check_pytorch`: scripts/check_pytorch.py loads pretrained critics (ReLU and Tanh) into
# pytorch_sac's DoubleQCritic with strict=True, and its autograd NTK of head 1 on the first pairs
# of a bag equals `ntk_sac ntk` on the same pairs (relative 1e-4; the script exits 1 otherwise).
# Skipped (exit 77) when PyTorch (python3-torch) is not installed.
# Usage: test_check_pytorch.sh path/to/ntk_sac REPOSITORY
set -euo pipefail
bin=$1
repo=$2
if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: PyTorch is not installed (scripts/install_deps.sh --bench installs python3-torch)"
  exit 77
fi
tmp=$(mktemp -d /tmp/ntk_sac_check_pytorch.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
"$bin" collect --task cartpole_swingup --episodes 1 --seed 3 --out "$tmp/e.bag" >"$tmp/log" 2>&1 ||
  { tail -n 20 "$tmp/log"; exit 1; }
for activation in relu tanh; do
  "$bin" pretrain --bag "$tmp/e.bag" --out "$tmp/$activation.safetensors" --hidden 32,24 \
    --activation "$activation" --epochs 2 --seed 5 >"$tmp/log" 2>&1 || { tail -n 20 "$tmp/log"; exit 1; }
  /usr/bin/python3 "$repo/scripts/check_pytorch.py" --tool "$bin" --critic "$tmp/$activation.safetensors" \
    --bag "$tmp/e.bag" --n 24
done
echo "check_pytorch: ReLU and Tanh critics load into pytorch_sac's DoubleQCritic, NTKs agree"
