#!/usr/bin/python3
"""Loads a pixel SAC+AE checkpoint of ntk_sac into pytorch_sac_ae's modules and checks that they
compute what ntk_sac computed on the same frames.

The modules are pytorch_sac_ae's (encoder.py PixelEncoder, decoder.py PixelDecoder, sac_ae.py
Actor, QFunction, Critic), rebuilt here with the same module names: encoder.convs.N, encoder.fc,
encoder.ln; Critic.Q1/Q2.trunk; Actor.trunk; PixelDecoder.fc, deconvs.N. Each of critic,
critic_target, actor and decoder loads its part of the checkpoint (`checkpoint.safetensors` of
`ntk_sac train --pixels`) with load_state_dict(strict=True). Given the output of
`ntk_sac pixel-outputs` (a batch of the checkpoint's replay buffer with the noises it drew), it
recomputes, as sac_ae.py does, the deterministic actions, the critic target, the critic, actor and
alpha losses and the decoder's reconstruction and latent losses, and compares them.

  scripts/load_pytorch_sac_ae.py RUN/checkpoint.safetensors [OUTPUTS.safetensors] [--tolerance 1e-4]
Needs Debian's python3-torch. Exit status: 0 loaded (and equal), 1 an output differs, 2 the file
does not fit.
"""
import argparse
import math
import os
import sys

import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # also through catkin's relay
from ntk_sac_torch import read_safetensors  # noqa: E402
from pytorch_sac_ae import Actor, Critic, PixelDecoder  # noqa: E402


def part(tensors, prefix):
    return {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}


def fail(message):
    print("load_pytorch_sac_ae: " + message, file=sys.stderr)
    sys.exit(2)


def build(path):
    tensors, meta = read_safetensors(path)
    if meta.get("format") != "ntk_sac.pixel_sac_agent":
        fail("%s is not a pixel SAC agent (format %s)" % (path, meta.get("format")))
    size, stack = int(meta["image_size"]), int(meta["frame_stack"])
    obs_shape = (3 * stack, size, size)
    action_dim, feature_dim = int(meta["action_dim"]), int(meta["feature_dim"])
    hidden = [int(w) for w in meta["hidden"].split(",")]
    strides = [int(s) for s in meta["strides"].split(",")]
    filters = int(meta["filters"])
    critic = Critic(obs_shape, action_dim, hidden, feature_dim, strides, filters)
    critic_target = Critic(obs_shape, action_dim, hidden, feature_dim, strides, filters)
    # log_std range: the run's settings (its config.yaml in the metadata; sac_ae.py's -10, 2).
    settings = dict(line.split("#")[0].split(":", 1) for line in meta["config"].splitlines()
                    if ":" in line.split("#")[0])
    actor = Actor(obs_shape, action_dim, hidden, feature_dim, strides, filters,
                  float(settings["pixel_log_std_min"]), float(settings["pixel_log_std_max"]))
    modules = {"critic.": critic, "critic_target.": critic_target, "actor.": actor}
    if meta["decoder"] == "pixel":
        modules["decoder."] = PixelDecoder(obs_shape, feature_dim, strides, filters)
    for prefix, module in modules.items():
        try:
            module.load_state_dict(part(tensors, prefix), strict=True)
        except RuntimeError as e:
            fail("%s: %s does not load: %s" % (path, prefix[:-1], e))
    # The actor's convolutions are the critic's (sac_ae.py ties them: copy_conv_weights_from).
    for a, c in zip(actor.encoder.convs, critic.encoder.convs):
        if not (torch.equal(a.weight, c.weight) and torch.equal(a.bias, c.bias)):
            fail("%s: actor.encoder.convs differ from critic.encoder.convs (they are tied)" % path)
        a.weight, a.bias = c.weight, c.bias
    print("loaded %s with strict=True: %s" % (path, ", ".join(p[:-1] for p in modules)))
    return modules, tensors["log_alpha"].exp().item(), action_dim


def check(modules, alpha, action_dim, outputs_path, tolerance):
    out, meta = read_safetensors(outputs_path)
    if meta.get("format") != "ntk_sac.pixel_outputs":
        fail("%s is not the output of ntk_sac pixel-outputs" % outputs_path)
    critic, critic_target, actor = modules["critic."], modules["critic_target."], modules["actor."]
    # Stacks of 8-bit frames: ntk_sac's floats are x / 255 of them, sac_ae's modules take x.
    obs, next_obs = ((out[k] * 255).round() for k in ("obs", "next_obs"))
    size = critic.encoder.convs[0].in_channels
    side = int(math.isqrt(obs.size(1) // size))
    obs, next_obs = obs.view(-1, size, side, side), next_obs.view(-1, size, side, side)
    ours, theirs = {}, {}
    with torch.no_grad():
        ours["deterministic_action"] = out["deterministic_action"]
        theirs["deterministic_action"] = actor(obs, torch.zeros_like(out["eps"]))[0]
        # sac_ae.py update_critic's target.
        _, policy_action, log_pi = actor(next_obs, out["next_eps"])
        target_q1, target_q2 = critic_target(next_obs, policy_action)
        target_v = torch.min(target_q1, target_q2) - alpha * log_pi
        target = out["reward"] + out["not_done"] * out["discount"].item() * target_v
        ours["critic_target"], theirs["critic_target"] = out["critic_target"], target
        q1, q2 = critic(obs, out["action"])
        theirs["critic_loss"] = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        theirs["mean_q"] = 0.5 * (q1.mean() + q2.mean())
        # update_actor_and_alpha, encoders detached.
        _, pi, log_pi = actor(obs, out["eps"], detach_encoder=True)
        actor_q1, actor_q2 = critic(obs, pi, detach_encoder=True)
        theirs["actor_loss"] = (alpha * log_pi - torch.min(actor_q1, actor_q2)).mean()
        theirs["entropy"] = -log_pi.mean()
        theirs["alpha_loss"] = (alpha * (-log_pi + action_dim)).mean()  # target entropy -|A|
        if "decoder." in modules:
            # update_decoder: preprocess_obs to 5 bits with the given noise, MSE, latent L2.
            h = critic.encoder(obs)
            target_obs = torch.floor(obs / 8) / 32 + out["dequantise"].view_as(obs) / 32 - 0.5
            theirs["reconstruction_loss"] = F.mse_loss(modules["decoder."](h), target_obs)
            theirs["latent_loss"] = (0.5 * h.pow(2).sum(1)).mean()
    worst = 0.0
    for name, value in theirs.items():
        mine = ours.get(name, out[name]).double()
        err = ((value.double() - mine).abs().max() / (1 + mine.abs().max())).item()
        worst = max(worst, err)
        print("%-20s max relative difference %.2e" % (name, err))
    if worst > tolerance:
        print("load_pytorch_sac_ae: outputs differ by %.2e > %.0e" % (worst, tolerance),
              file=sys.stderr)
        sys.exit(1)
    print("same outputs within %.0e on %d transitions" % (tolerance, obs.size(0)))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("outputs", nargs="?", help="the output of ntk_sac pixel-outputs")
    parser.add_argument("--tolerance", type=float, default=1e-4)
    args = parser.parse_args()
    modules, alpha, action_dim = build(args.checkpoint)
    if args.outputs:
        check(modules, alpha, action_dim, args.outputs, args.tolerance)


if __name__ == "__main__":
    main()
