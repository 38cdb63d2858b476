#!/bin/bash
# Pixel pretraining step-size scan: 10 random episodes of cartpole_swingup from pixels (action
# repeat 8), Algorithm 1 on SAC-AE's whole critic at a = b = 1, mu = 1e-4 (the paper's pixel
# values), batch 128, 10 epochs, each lr from the same initial critic (seed 1).
# Run 2026-12-23 18:43-18:52 UTC on a frozen build of fbf3eb8 (nice 10, beside a 2-run study).
# Usage: scan.sh LR... in an empty directory, with the ntk_sac tool on PATH.
B=$(dirname "$(command -v ntk_sac)")
[ -f cs10.bag ] || $B/ntk_sac collect --task cartpole_swingup --episodes 10 --seed 1 --pixels --out cs10.bag > collect.log 2>&1
for lr in "$@"; do
  [ -f lr_$lr.json ] && continue
  /usr/bin/time -v $B/ntk_sac pretrain --bag cs10.bag --task cartpole_swingup --a 1 --b 1 --mu 1e-4 --lr $lr \
    --epochs 10 --batch 128 --seed 1 --threads 1 --out critic_$lr.safetensors --json > lr_$lr.json.part 2> lr_$lr.log \
    && mv lr_$lr.json.part lr_$lr.json
done
