#!/usr/bin/env bash
# ctest `load_pytorch_sac_ae`: a tiny `ntk_sac train --pixels` run's checkpoint loads with
# strict=True into pytorch_sac_ae's Critic, Actor and PixelDecoder (scripts/load_pytorch_sac_ae.py)
# and they compute what `ntk_sac pixel-outputs` computed on the same frames: deterministic actions,
# critic targets, the critic, actor, alpha and decoder losses; a state agent's checkpoint is
# refused. Skipped (exit 77) when PyTorch (python3-torch) is not installed.
# Usage: test_load_pytorch_sac_ae.sh path/to/ntk_sac REPOSITORY
set -euo pipefail
bin=$1
repo=$2
tmp=$(mktemp -d /tmp/ntk_sac_load_pytorch_sac_ae.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
"$bin" train --pixels --task cartpole_swingup --image-size 24 --steps 60 --pixel-init-steps 30 \
  --pixel-hidden 32,32 --pixel-batch-size 8 --pixel-replay-capacity 500 --eval-episodes 0 \
  --threads 1 --seed 2 --out "$tmp/run" >"$tmp/train.log" 2>&1 ||
  { tail -n 20 "$tmp/train.log"; exit 1; }
"$bin" pixel-outputs --checkpoint "$tmp/run/checkpoint.safetensors" --n 16 \
  --out "$tmp/outputs.safetensors"
"$bin" train --task cartpole_swingup --steps 20 --num-seed-steps 10 --hidden 8 --batch 4 \
  --eval-episodes 0 --ntk-every 0 --out "$tmp/state" >"$tmp/state.log" 2>&1 ||
  { tail -n 20 "$tmp/state.log"; exit 1; }
status=0
"$bin" pixel-outputs --checkpoint "$tmp/state/checkpoint.safetensors" --out "$tmp/x" \
  2>"$tmp/err" || status=$?
[ $status -eq 2 ] && grep -q "not a pixel SAC agent's checkpoint" "$tmp/err" ||
  { cat "$tmp/err"; echo "FAIL: pixel-outputs took a state checkpoint (exit $status)"; exit 1; }
if ! /usr/bin/python3 -c 'import torch' 2>/dev/null; then
  echo "SKIPPED: PyTorch is not installed (scripts/install_deps.sh --bench installs python3-torch)"
  exit 77
fi
load=$repo/scripts/load_pytorch_sac_ae.py
/usr/bin/python3 "$load" "$tmp/run/checkpoint.safetensors" "$tmp/outputs.safetensors" |
  tee "$tmp/out"
grep -q "^same outputs within" "$tmp/out" || { echo "FAIL: outputs not compared"; exit 1; }
status=0
/usr/bin/python3 "$load" "$tmp/state/checkpoint.safetensors" 2>"$tmp/err" || status=$?
cat "$tmp/err"
[ $status -eq 2 ] && grep -q "is not a pixel SAC agent (format ntk_sac.sac_agent)" "$tmp/err" ||
  { echo "FAIL: a state checkpoint was not refused (exit $status)"; exit 1; }
echo "load_pytorch_sac_ae: the pixel agent loads into pytorch_sac_ae's modules, same outputs"
