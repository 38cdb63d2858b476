#!/usr/bin/python3
"""One SAC update step in PyTorch, as pytorch_sac's agent/sac.py does it, timed on the CPU: what
bench_sac's BM_Update is compared with (bench/compare_pytorch.sh runs both side by side).

Per step, on a fixed batch of walker's shapes (obs 24, action 6): the critic update (target from
the actor's sample at s' through the target critic, MSE of both heads, Adam), the actor and
temperature updates (Adam), and the soft target update (tau 0.005). pytorch_sac's defaults:
hidden depth 2, learning rates 1e-4, Adam betas (0.9, 0.999), initial temperature 0.1, discount
0.99, target entropy -|A|, log std bounds (-5, 2), orthogonal initialisation.
With --fourier, the critic heads and the actor start with learned Fourier features as FFN's
(Yang, Ajay and Agrawal, ICLR 2022; geyang/ffn): sin(pi (W x + c)) with 40 features per input
(walker: 1200 for the critic, 960 for the actor) before the two hidden layers.
Prints one line: "... SAC step median X ms (critic C, actor+alpha A, target T)".
Usage: bench/pytorch_sac_update.py [--hidden 1024] [--batch 1024] [--threads 2] [--steps 30]
       [--fourier]
Needs Debian's python3-torch.
"""
import argparse
import math
import os
import statistics
import sys
import time

import torch
import torch.nn.functional as F

# pytorch_sac's actor distribution, from scripts/ (beside this file once installed).
here = os.path.dirname(os.path.realpath(__file__))
sys.path[:0] = [here, os.path.join(here, "..", "scripts")]
from ntk_sac_torch import SquashedNormal  # noqa: E402


def mlp(inputs, hidden, outputs, depth=2):
    layers, width = [], inputs
    for _ in range(depth):
        layers += [torch.nn.Linear(width, hidden), torch.nn.ReLU(inplace=True)]
        width = hidden
    net = torch.nn.Sequential(*layers, torch.nn.Linear(width, outputs))
    for m in net:
        if isinstance(m, torch.nn.Linear):
            torch.nn.init.orthogonal_(m.weight.data)
            m.bias.data.zero_()
    return net


class LFF(torch.nn.Module):
    """Learned Fourier features: sin(pi (W x + c)), W ~ N(0, (scale / inputs)^2), c ~ U(-1, 1)."""

    def __init__(self, inputs, features, scale=1e-3):
        super().__init__()
        self.linear = torch.nn.Linear(inputs, features)
        torch.nn.init.normal_(self.linear.weight, 0.0, scale / inputs)
        torch.nn.init.uniform_(self.linear.bias, -1.0, 1.0)

    def forward(self, x):
        return torch.sin(math.pi * self.linear(x))


def head(inputs, hidden, outputs, fourier):
    """An MLP, or FFN's LFF (40 features per input) followed by the MLP."""
    if not fourier:
        return mlp(inputs, hidden, outputs)
    return torch.nn.Sequential(LFF(inputs, 40 * inputs), mlp(40 * inputs, hidden, outputs))


class Critic(torch.nn.Module):
    def __init__(self, obs, act, hidden, fourier=False):
        super().__init__()
        self.q1 = head(obs + act, hidden, 1, fourier)
        self.q2 = head(obs + act, hidden, 1, fourier)

    def forward(self, o, a):
        x = torch.cat([o, a], dim=-1)
        return self.q1(x), self.q2(x)


class Actor(torch.nn.Module):
    def __init__(self, obs, act, hidden, log_std_bounds=(-5.0, 2.0), fourier=False):
        super().__init__()
        self.trunk, self.bounds = head(obs, hidden, 2 * act, fourier), log_std_bounds

    def forward(self, o):
        mu, log_std = self.trunk(o).chunk(2, dim=-1)
        lo, hi = self.bounds
        log_std = lo + 0.5 * (hi - lo) * (torch.tanh(log_std) + 1)
        return SquashedNormal(mu, log_std.exp())


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--hidden", type=int, default=1024)
    p.add_argument("--batch", type=int, default=1024)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--warmup", type=int, default=5)
    p.add_argument("--obs", type=int, default=24)
    p.add_argument("--act", type=int, default=6)
    p.add_argument("--fourier", action="store_true", help="FFN's LFF first layers")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    O, A, H, B = args.obs, args.act, args.hidden, args.batch
    fourier = args.fourier
    critic, target = Critic(O, A, H, fourier), Critic(O, A, H, fourier)
    actor = Actor(O, A, H, fourier=fourier)
    target.load_state_dict(critic.state_dict())
    log_alpha = torch.tensor(math.log(0.1), requires_grad=True)
    adam = dict(lr=1e-4, betas=(0.9, 0.999))
    critic_opt = torch.optim.Adam(critic.parameters(), **adam)
    actor_opt = torch.optim.Adam(actor.parameters(), **adam)
    alpha_opt = torch.optim.Adam([log_alpha], **adam)
    discount, tau, target_entropy = 0.99, 0.005, -float(A)
    obs, next_obs = torch.randn(B, O), torch.randn(B, O)
    action, reward, not_done = torch.rand(B, A) * 2 - 1, torch.randn(B, 1), torch.ones(B, 1)

    def update_critic():
        dist = actor(next_obs)
        next_action = dist.rsample()
        log_prob = dist.log_prob(next_action).sum(-1, keepdim=True)
        t1, t2 = target(next_obs, next_action)
        target_q = (reward + not_done * discount *
                    (torch.min(t1, t2) - log_alpha.exp().detach() * log_prob)).detach()
        q1, q2 = critic(obs, action)
        loss = F.mse_loss(q1, target_q) + F.mse_loss(q2, target_q)
        critic_opt.zero_grad()
        loss.backward()
        critic_opt.step()

    def update_actor_and_alpha():
        dist = actor(obs)
        a = dist.rsample()
        log_prob = dist.log_prob(a).sum(-1, keepdim=True)
        q1, q2 = critic(obs, a)
        actor_loss = (log_alpha.exp().detach() * log_prob - torch.min(q1, q2)).mean()
        actor_opt.zero_grad()
        actor_loss.backward()
        actor_opt.step()
        alpha_loss = (log_alpha.exp() * (-log_prob - target_entropy).detach()).mean()
        alpha_opt.zero_grad()
        alpha_loss.backward()
        alpha_opt.step()

    def update_target():
        with torch.no_grad():
            for src, dst in zip(critic.parameters(), target.parameters()):
                dst.data.copy_(tau * src.data + (1 - tau) * dst.data)

    def ms(fn):
        start = time.perf_counter()
        fn()
        return (time.perf_counter() - start) * 1e3

    times = {"critic": [], "actor+alpha": [], "target": [], "total": []}
    for step in range(args.warmup + args.steps):
        c, a, t = ms(update_critic), ms(update_actor_and_alpha), ms(update_target)
        if step >= args.warmup:
            for k, v in (("critic", c), ("actor+alpha", a), ("target", t), ("total", c + a + t)):
                times[k].append(v)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"torch {torch.__version__}, {torch.get_num_threads()} thread(s), hidden {H}, batch {B}"
          f"{', LFF ' + str(40 * (O + A)) + '/' + str(40 * O) if fourier else ''}: "
          f"SAC step median {med['total']:.2f} ms (critic {med['critic']:.2f}, "
          f"actor+alpha {med['actor+alpha']:.2f}, target {med['target']:.2f})")


if __name__ == "__main__":
    main()
