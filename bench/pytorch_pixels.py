#!/usr/bin/python3
"""SAC+AE in PyTorch on the CPU (scripts/pytorch_sac_ae.py: pytorch_sac_ae's modules and update,
its defaults), the architecture of ntk_sac's pixel agent, timed as `ntk_sac bench pixels` times
ours:
  (a) the encoder (4 convs 3x3, 32 filters, strides 2 1 1 1 -> fc 50 -> LayerNorm -> tanh):
      forward, then backward with parameter gradients (no gradient of the frames), batch 128;
  (b) one full SAC+AE update at batch 128: critic + encoder (Adam), actor + alpha on even steps,
      soft targets on even steps (tau 0.01 heads, 0.05 encoder), decoder and encoder on the
      reconstruction + latent loss, decoder weight decay.
Frames are 9x84x84 (frame stack 3), one action dimension (cartpole), trunks 1024 x 2.
Prints "encoder forward+backward median X ms" and "SAC+AE update median Y ms", with the process's
peak resident memory and its resident memory before the agent was built.
Usage: bench/pytorch_pixels.py [--threads 2] [--batch 128] [--reps 5] (Debian's python3-torch)
"""
import argparse
import os
import resource
import statistics
import sys
import time

import torch

here = os.path.dirname(os.path.realpath(__file__))
sys.path[:0] = [here, os.path.join(here, "..", "scripts")]  # installed side by side, or the tree
from pytorch_sac_ae import PixelEncoder, SacAe  # noqa: E402


def median_ms(fn, reps, warmup=2):
    times = []
    for i in range(warmup + reps):
        start = time.perf_counter()
        fn(i)
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def resident_mb():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--reps", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    b = args.batch
    obs = torch.randint(0, 256, (b, 9, 84, 84)).float()  # frame stacks of bytes, as sac_ae.py's
    encoder = PixelEncoder((9, 84, 84), 50, [2, 1, 1, 1], 32)
    g = torch.randn(b, 50)

    def encoder_step(_):
        encoder.zero_grad(set_to_none=False)
        encoder(obs).backward(g)

    print(f"torch {torch.__version__} threads={args.threads} mkldnn={torch.backends.mkldnn.is_available()} "
          f"batch={b}: encoder forward+backward median {median_ms(encoder_step, args.reps):.1f} ms", flush=True)
    resident_before = resident_mb()
    agent = SacAe((9, 84, 84), 1, {"hidden": [1024, 1024], "feature_dim": 50}, 1000, seed=1)
    action, reward = torch.rand(b, 1) * 2 - 1, torch.rand(b, 1)
    next_obs = torch.randint(0, 256, (b, 9, 84, 84)).float()
    update_ms = median_ms(lambda step: agent.update(obs, action, reward, next_obs, step), args.reps)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e6
    print(f"torch threads={args.threads} batch={b}: SAC+AE update median {update_ms:.1f} ms  "
          f"peak resident {peak:.0f} MB, {resident_before:.0f} MB before the agent was built")


if __name__ == "__main__":
    main()
