#!/usr/bin/python3
"""The pixel encoder of nn::make_pixel_encoder in PyTorch, timed as BM_PixelEncoder times ours:
forward, then backward with weight and input gradients, batch 128 of 9 x 84 x 84.
Usage: bench/pytorch_encoder.py [--batch 128] [--threads 1] [--steps 10]"""
import argparse
import statistics
import time

import torch


def encoder(channels=9, filters=32, strides=(2, 1, 1, 1), feature_dim=50, size=84):
    layers = []
    for stride in strides:
        layers += [torch.nn.Conv2d(channels, filters, 3, stride=stride), torch.nn.ReLU()]
        channels = filters
        size = (size - 3) // stride + 1
    layers += [torch.nn.Flatten(), torch.nn.Linear(filters * size * size, feature_dim),
               torch.nn.LayerNorm(feature_dim), torch.nn.Tanh()]
    return torch.nn.Sequential(*layers)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    net = encoder()
    x = torch.rand(args.batch, 9, 84, 84, requires_grad=True)
    g = torch.randn(args.batch, 50)
    times = []
    for step in range(args.steps + 2):  # two warm-up steps
        start = time.perf_counter()
        net.zero_grad(set_to_none=False)
        x.grad = None
        net(x).backward(g)
        if step >= 2:
            times.append(time.perf_counter() - start)
    print(f"torch {torch.__version__} threads={args.threads} mkldnn={torch.backends.mkldnn.is_available()} "
          f"batch={args.batch}: encoder forward+backward median {1e3 * statistics.median(times):.1f} ms")


if __name__ == "__main__":
    main()
