#!/usr/bin/python3
"""Loads an ntk_sac critic file into pytorch_sac's DoubleQCritic and checks it against ntk_sac.

Reads the safetensors file with json + torch only, load_state_dict(strict=True) into the
DoubleQCritic of pytorch_sac (agent/critic.py, rebuilt here: two MLPs on concat(obs, action)),
computes with torch.autograd the empirical NTK of head 1 on the first N state-action pairs of a
bag and compares it with `ntk_sac ntk --json` on the same critic and bag.

  scripts/check_pytorch.py --tool build/ws/devel/lib/ntk_sac/ntk_sac \
      --critic critic.safetensors --bag experience.bag [--n 32]
Needs Debian's python3-torch and python3-rosbag. Exits 1 if the two disagree.
"""
import argparse
import json
import os
import subprocess
import sys

import rosbag
import torch

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # also through catkin's relay
from ntk_sac_torch import DoubleQCritic, read_safetensors  # noqa: E402


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--tool", required=True)
    p.add_argument("--critic", required=True)
    p.add_argument("--bag", required=True)
    p.add_argument("--topic", default="/transition")
    p.add_argument("--n", type=int, default=32)
    args = p.parse_args()

    tensors, meta = read_safetensors(args.critic)
    hidden = [int(w) for w in meta["hidden"].split(",")]
    critic = DoubleQCritic(int(meta["obs_dim"]), int(meta["action_dim"]), hidden,
                           meta["activation"]).double()
    critic.load_state_dict({k: v.double() for k, v in tensors.items()}, strict=True)

    obs, act = [], []
    with rosbag.Bag(args.bag) as bag:
        for _, msg, _ in bag.read_messages(topics=[args.topic]):
            obs.append(list(msg.observation))
            act.append(list(msg.action))
            if len(obs) == args.n:
                break
    obs, act = torch.tensor(obs, dtype=torch.float64), torch.tensor(act, dtype=torch.float64)

    params = list(critic.Q1.parameters())
    grads = []
    for i in range(len(obs)):
        q1, _ = critic(obs[i:i + 1], act[i:i + 1])
        grads.append(torch.cat([g.reshape(-1) for g in torch.autograd.grad(q1.sum(), params)]))
    jac = torch.stack(grads)
    k = jac @ jac.T
    n = k.shape[0]
    diag = k.diagonal().mean().item()
    off = (k.abs().sum() - k.diagonal().abs().sum()).item() / (n * (n - 1))

    out = subprocess.run([args.tool, "ntk", "--critic", args.critic, "--bag", args.bag,
                          "--topic", args.topic, "--n", str(n), "--shuffle", "-1", "--json"],
                         check=True, capture_output=True, text=True).stdout
    ours = json.loads(out)
    ours = ours[0] if isinstance(ours, list) else ours
    print(f"load_state_dict(strict=True): ok ({len(tensors)} tensors, hidden {hidden}, "
          f"{meta['activation']})")
    print(f"NTK of head 1 on {n} pairs   torch: diag {diag:.6g} |off| {off:.6g}   "
          f"ntk_sac: diag {ours['mean_diagonal']:.6g} |off| {ours['mean_abs_off_diagonal']:.6g}")
    rel = max(abs(diag - ours["mean_diagonal"]) / abs(diag),
              abs(off - ours["mean_abs_off_diagonal"]) / abs(off))
    print(f"largest relative difference {rel:.2e}")
    return 0 if rel < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())
