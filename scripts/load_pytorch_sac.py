#!/usr/bin/python3
"""Loads a whole ntk_sac SAC checkpoint into pytorch_sac's SACAgent and resumes training in PyTorch.

The agent is pytorch_sac's (agent/sac.py, agent/critic.py, agent/actor.py), rebuilt here with
the same module names: critic and critic_target are DoubleQCritic (Q1, Q2: MLPs on
concat(obs, action)), actor is DiagGaussianActor (trunk: an MLP to [mu, log_std]), log_alpha a
0-d tensor, and three torch.optim.Adam (critic, actor, log_alpha). The checkpoint
(`checkpoint.safetensors` of an `ntk_sac train` run or of agent_node) is read with json + torch
only; networks load with load_state_dict(strict=True); the flat Adam moments are cut into
torch.optim.Adam's per-parameter state as docs/checkpoints.md describes. With the checkpoint's
replay buffer it then runs --updates SAC updates (pytorch_sac's update()) and prints the losses.

  scripts/load_pytorch_sac.py RUN/checkpoint.safetensors [--updates 10]
Needs Debian's python3-torch. Exit status: 0 loaded (and updated), 2 the file does not fit.
"""
import argparse
import math
import os
import sys

import torch
import torch.nn.functional as F
from torch import nn

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # also through catkin's relay
from ntk_sac_torch import DoubleQCritic, SquashedNormal, mlp, read_safetensors  # noqa: E402


class DiagGaussianActor(nn.Module):
    def __init__(self, obs_dim, action_dim, hidden, activation, log_std_bounds):
        super().__init__()
        self.log_std_bounds = log_std_bounds
        self.trunk = mlp(obs_dim, hidden, 2 * action_dim, activation)

    def forward(self, obs):
        mu, log_std = self.trunk(obs).chunk(2, dim=-1)
        low, high = self.log_std_bounds
        log_std = low + 0.5 * (high - low) * (torch.tanh(log_std) + 1)
        return SquashedNormal(mu, log_std.exp())


def config_value(config, key):
    """A value of the run's config (YAML lines `key: value  # help` in metadata `config`)."""
    for line in config.splitlines():
        name, _, rest = line.partition(":")
        if name.strip() == key:
            return rest.split("#")[0].strip()
    raise KeyError(key)


class SACAgent:
    def __init__(self, meta):
        config = meta.get("config", "")
        get = lambda key, default: config_value(config, key) if config else default
        obs_dim, action_dim = int(meta["obs_dim"]), int(meta["action_dim"])
        hidden = [int(w) for w in meta["hidden"].split(",")]
        activation = meta["activation"]
        self.discount = float(get("discount", 0.99))
        self.critic_tau = float(get("critic_tau", 0.005))
        self.actor_update_frequency = int(get("actor_update_frequency", 1))
        self.critic_target_update_frequency = int(get("critic_target_update_frequency", 2))
        self.batch_size = int(get("batch_size", 1024))
        self.learnable_temperature = get("learnable_temperature", "true") == "true"
        entropy = get("target_entropy", "auto")
        self.target_entropy = -float(action_dim) if entropy == "auto" else float(entropy)
        bounds = (float(get("log_std_min", -5)), float(get("log_std_max", 2)))
        self.critic = DoubleQCritic(obs_dim, action_dim, hidden, activation)
        self.critic_target = DoubleQCritic(obs_dim, action_dim, hidden, activation)
        self.actor = DiagGaussianActor(obs_dim, action_dim, hidden, activation, bounds)
        self.log_alpha = torch.tensor(math.log(float(get("init_temperature", 0.1))))
        self.log_alpha.requires_grad = True
        betas = lambda key: tuple(float(b) for b in get(key, "0.9,0.999").split(","))
        self.actor_optimizer = torch.optim.Adam(self.actor.parameters(),
                                                lr=float(get("actor_lr", 1e-4)),
                                                betas=betas("actor_betas"))
        self.critic_optimizer = torch.optim.Adam(self.critic.parameters(),
                                                 lr=float(get("critic_lr", 1e-4)),
                                                 betas=betas("critic_betas"))
        self.log_alpha_optimizer = torch.optim.Adam([self.log_alpha],
                                                    lr=float(get("alpha_lr", 1e-4)),
                                                    betas=betas("alpha_betas"))

    @property
    def alpha(self):
        return self.log_alpha.exp()

    def update_critic(self, obs, action, reward, next_obs, not_done):
        dist = self.actor(next_obs)
        next_action = dist.rsample()
        log_prob = dist.log_prob(next_action).sum(-1, keepdim=True)
        target_q1, target_q2 = self.critic_target(next_obs, next_action)
        target_v = torch.min(target_q1, target_q2) - self.alpha.detach() * log_prob
        target_q = (reward + not_done * self.discount * target_v).detach()
        q1, q2 = self.critic(obs, action)
        loss = F.mse_loss(q1, target_q) + F.mse_loss(q2, target_q)
        self.critic_optimizer.zero_grad()
        loss.backward()
        self.critic_optimizer.step()
        return loss.item()

    def update_actor_and_alpha(self, obs):
        dist = self.actor(obs)
        action = dist.rsample()
        log_prob = dist.log_prob(action).sum(-1, keepdim=True)
        q1, q2 = self.critic(obs, action)
        loss = (self.alpha.detach() * log_prob - torch.min(q1, q2)).mean()
        self.actor_optimizer.zero_grad()
        loss.backward()
        self.actor_optimizer.step()
        if self.learnable_temperature:
            alpha_loss = (self.alpha * (-log_prob - self.target_entropy).detach()).mean()
            self.log_alpha_optimizer.zero_grad()
            alpha_loss.backward()
            self.log_alpha_optimizer.step()
        return loss.item()

    def update(self, batch, step):
        stats = {"critic_loss": self.update_critic(*batch)}
        if step % self.actor_update_frequency == 0:
            stats["actor_loss"] = self.update_actor_and_alpha(batch[0])
        if step % self.critic_target_update_frequency == 0:
            with torch.no_grad():
                for p, t in zip(self.critic.parameters(), self.critic_target.parameters()):
                    t.mul_(1 - self.critic_tau).add_(self.critic_tau * p)
        return stats


class Misfit(Exception):
    """The checkpoint does not fit the agent (exit status 2)."""


def under(tensors, prefix):
    return {k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}


def load_adam(optimizer, params, tensors, meta, name):
    """ntk_sac keeps one flat exp_avg and exp_avg_sq over the optimiser's parameters, in the
    order of module.parameters() (each tensor row-major, as torch flattens it), and one step
    count: torch.optim.Adam keeps them per parameter."""
    exp_avg, exp_avg_sq = tensors[name + ".exp_avg"], tensors[name + ".exp_avg_sq"]
    total = sum(p.numel() for p in params)
    if exp_avg.numel() != total or exp_avg_sq.numel() != total:
        raise Misfit("%s: %d moments for %d parameters" % (name, exp_avg.numel(), total))
    step, offset = float(meta[name + ".step"]), 0
    for p in params:
        n = p.numel()
        optimizer.state[p] = {
            "step": torch.tensor(step),
            "exp_avg": exp_avg[offset:offset + n].reshape(p.shape).clone(),
            "exp_avg_sq": exp_avg_sq[offset:offset + n].reshape(p.shape).clone(),
        }
        offset += n


def load_agent(path):
    tensors, meta = read_safetensors(path)
    if "actor.trunk.0.weight" not in tensors or "log_alpha" not in tensors:
        raise Misfit("not a whole agent (format %s): no actor or log_alpha" %
                     meta.get("format", "?"))
    agent = SACAgent(meta)
    try:
        agent.critic.load_state_dict(under(tensors, "critic."), strict=True)
        agent.critic_target.load_state_dict(under(tensors, "critic_target."), strict=True)
        agent.actor.load_state_dict(under(tensors, "actor."), strict=True)
    except RuntimeError as e:
        raise Misfit(str(e))
    log_alpha = tensors["log_alpha"]
    if log_alpha.shape == (1,):  # written before log_alpha was 0-d, as pytorch_sac's
        print("note: log_alpha of shape [1] (an older checkpoint) read as a 0-d tensor")
        log_alpha = log_alpha.reshape(())
    if log_alpha.shape != agent.log_alpha.shape:
        raise Misfit("log_alpha has shape %s, pytorch_sac's is []" % list(log_alpha.shape))
    with torch.no_grad():
        agent.log_alpha.copy_(log_alpha)
    load_adam(agent.critic_optimizer, list(agent.critic.parameters()), tensors, meta,
              "critic_optimizer")
    load_adam(agent.actor_optimizer, list(agent.actor.parameters()), tensors, meta,
              "actor_optimizer")
    load_adam(agent.log_alpha_optimizer, [agent.log_alpha], tensors, meta, "log_alpha_optimizer")
    return agent, tensors, meta


def replay_transitions(tensors):
    """(obs, action, reward, next_obs, not_done_no_max) of the checkpoint's replay buffer: row k
    starts a transition when starts_transition[k] is 1, its next observation is row k + 1."""
    starts = tensors["replay.starts_transition"].nonzero().flatten()
    obs = tensors["replay.obs"]
    return (obs[starts], tensors["replay.action"][starts],
            tensors["replay.reward"][starts].unsqueeze(1), obs[starts + 1],
            tensors["replay.not_done_no_max"][starts].unsqueeze(1))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("checkpoint", help="whole-agent checkpoint (RUN/checkpoint.safetensors)")
    p.add_argument("--updates", type=int, default=10, help="SAC updates to run after loading")
    p.add_argument("--seed", type=int, default=0, help="torch seed of the batches and the noise")
    args = p.parse_args()
    torch.manual_seed(args.seed)
    try:
        agent, tensors, meta = load_agent(args.checkpoint)
    except (Misfit, KeyError) as e:
        print("load_pytorch_sac: %s: %s" % (args.checkpoint, e), file=sys.stderr)
        return 2
    step = int(meta.get("loop.step", 0))
    print("loaded %s (format %s, step %d): critic, critic_target, actor, log_alpha %.4f, "
          "Adam states at step %s" % (args.checkpoint, meta.get("format", "?"), step,
                                      agent.log_alpha.item(), meta["critic_optimizer.step"]))
    if args.updates <= 0:
        return 0
    if "replay.obs" not in tensors:
        print("load_pytorch_sac: %s holds no replay buffer (a run with checkpoint_replay false): "
              "nothing to train on" % args.checkpoint, file=sys.stderr)
        return 2
    data = replay_transitions(tensors)
    n = data[0].shape[0]
    before = [p.detach().clone() for p in agent.critic.parameters()]
    for k in range(args.updates):
        idx = torch.randint(0, n, (agent.batch_size,))
        stats = agent.update([x[idx] for x in data], step + k)
        if not all(math.isfinite(v) for v in stats.values()):
            print("load_pytorch_sac: update %d: non-finite %s" % (k, stats), file=sys.stderr)
            return 1
        print("update %d (step %d): %s, alpha %.5f" %
              (k + 1, step + k, ", ".join("%s %.5g" % kv for kv in stats.items()),
               agent.alpha.item()))
    moved = max((a - b).abs().max().item() for a, b in zip(agent.critic.parameters(), before))
    print("resumed %d updates on %d replayed transitions; critic parameters moved by up to %.3g" %
          (args.updates, n, moved))
    return 0


if __name__ == "__main__":
    sys.exit(main())
