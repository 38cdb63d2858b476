#!/usr/bin/python3
"""SAC+AE in PyTorch on the CPU, the architecture of ntk_sac's pixel agent (pytorch_sac_ae's
sac_ae.py, its defaults), timed as `ntk_sac bench pixels` times ours:
  (a) the encoder (4 convs 3x3, 32 filters, strides 2 1 1 1 -> fc 50 -> LayerNorm -> tanh):
      forward, then backward with parameter gradients (no gradient of the frames), batch 128;
  (b) one full SAC+AE update at batch 128: critic + encoder (Adam), actor + alpha on even steps,
      soft targets on even steps (tau 0.01 heads, 0.05 encoder), decoder and encoder on the
      reconstruction + latent loss, decoder weight decay.
Frames are 9x84x84 (frame stack 3), one action dimension (cartpole), trunks 1024 x 2.
Prints "encoder forward+backward median X ms" and "SAC+AE update median Y ms".
Usage: bench/pytorch_pixels.py [--threads 2] [--batch 128] [--reps 5] (Debian's python3-torch)
"""
import argparse
import math
import statistics
import time

import torch
import torch.nn as nn
import torch.nn.functional as F


class Encoder(nn.Module):
    def __init__(self, channels=9, filters=32, strides=(2, 1, 1, 1), feature_dim=50, size=84):
        super().__init__()
        self.convs = nn.ModuleList()
        for stride in strides:
            self.convs.append(nn.Conv2d(channels, filters, 3, stride=stride))
            channels = filters
            size = (size - 3) // stride + 1
        self.out_size = size
        self.fc = nn.Linear(filters * size * size, feature_dim)
        self.ln = nn.LayerNorm(feature_dim)

    def forward(self, obs, detach=False):
        h = obs
        for conv in self.convs:
            h = torch.relu(conv(h))
        h = h.flatten(1)
        if detach:
            h = h.detach()
        return torch.tanh(self.ln(self.fc(h)))


def trunk(inputs, outputs, hidden=1024):
    return nn.Sequential(nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden),
                         nn.ReLU(), nn.Linear(hidden, outputs))


class Actor(nn.Module):
    def __init__(self, actions, log_std_min=-10.0, log_std_max=2.0):
        super().__init__()
        self.encoder = Encoder()
        self.trunk = trunk(50, 2 * actions)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def forward(self, obs, detach=False):
        mu, log_std = self.trunk(self.encoder(obs, detach)).chunk(2, dim=-1)
        log_std = torch.tanh(log_std)
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (log_std + 1)
        noise = torch.randn_like(mu)
        pi = mu + noise * log_std.exp()
        log_pi = ((-0.5 * noise.pow(2) - log_std).sum(-1, keepdim=True)
                  - 0.5 * math.log(2 * math.pi) * mu.size(-1))
        mu, pi = torch.tanh(mu), torch.tanh(pi)
        log_pi -= torch.log(F.relu(1 - pi.pow(2)) + 1e-6).sum(-1, keepdim=True)
        return mu, pi, log_pi


class Critic(nn.Module):
    def __init__(self, actions):
        super().__init__()
        self.encoder = Encoder()
        self.Q1, self.Q2 = trunk(50 + actions, 1), trunk(50 + actions, 1)

    def forward(self, obs, action, detach=False):
        h = torch.cat([self.encoder(obs, detach), action], dim=1)
        return self.Q1(h), self.Q2(h)


class Decoder(nn.Module):
    def __init__(self, channels=9, filters=32, size=35):
        super().__init__()
        self.filters, self.size = filters, size
        self.fc = nn.Linear(50, filters * size * size)
        self.deconvs = nn.ModuleList([nn.ConvTranspose2d(filters, filters, 3) for _ in range(3)])
        self.deconvs.append(nn.ConvTranspose2d(filters, channels, 3, stride=2, output_padding=1))

    def forward(self, h):
        x = torch.relu(self.fc(h)).view(-1, self.filters, self.size, self.size)
        for deconv in self.deconvs[:-1]:
            x = torch.relu(deconv(x))
        return self.deconvs[-1](x)


def soft_update(net, target, tau):
    with torch.no_grad():
        for p, q in zip(net.parameters(), target.parameters()):
            q.mul_(1 - tau).add_(tau * p)


class SacAe:
    def __init__(self, actions=1):
        self.actor, self.critic, self.critic_target = Actor(actions), Critic(actions), Critic(actions)
        self.critic_target.load_state_dict(self.critic.state_dict())
        for src, dst in zip(self.critic.encoder.convs, self.actor.encoder.convs):  # tied convs
            dst.weight, dst.bias = src.weight, src.bias
        self.decoder = Decoder()
        self.log_alpha = torch.tensor(0.1).log().requires_grad_(True)
        self.target_entropy = -float(actions)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-3, betas=(0.9, 0.999))
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=1e-3, betas=(0.9, 0.999))
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=1e-4, betas=(0.5, 0.999))
        self.encoder_opt = torch.optim.Adam(self.critic.encoder.parameters(), lr=1e-3)
        self.decoder_opt = torch.optim.Adam(self.decoder.parameters(), lr=1e-3, weight_decay=1e-7)

    def update(self, obs, action, reward, next_obs, not_done, step):
        alpha = self.log_alpha.exp()
        with torch.no_grad():
            _, next_pi, next_log_pi = self.actor(next_obs)
            tq1, tq2 = self.critic_target(next_obs, next_pi)
            target = reward + not_done * 0.99 * (torch.min(tq1, tq2) - alpha.detach() * next_log_pi)
        q1, q2 = self.critic(obs, action)
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        if step % 2 == 0:
            _, pi, log_pi = self.actor(obs, detach=True)
            aq1, aq2 = self.critic(obs, pi, detach=True)
            actor_loss = (alpha.detach() * log_pi - torch.min(aq1, aq2)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            alpha_loss = (alpha * (-log_pi - self.target_entropy).detach()).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            soft_update(self.critic.Q1, self.critic_target.Q1, 0.01)
            soft_update(self.critic.Q2, self.critic_target.Q2, 0.01)
            soft_update(self.critic.encoder, self.critic_target.encoder, 0.05)
        h = self.critic.encoder(obs)
        target_obs = torch.floor(obs * 255 / 8) / 32 + torch.rand_like(obs) / 32 - 0.5
        rec_loss = F.mse_loss(self.decoder(h), target_obs)
        loss = rec_loss + 1e-6 * (0.5 * h.pow(2).sum(1)).mean()
        self.encoder_opt.zero_grad()
        self.decoder_opt.zero_grad()
        loss.backward()
        self.encoder_opt.step()
        self.decoder_opt.step()


def median_ms(fn, reps, warmup=2):
    times = []
    for i in range(warmup + reps):
        start = time.perf_counter()
        fn(i)
        if i >= warmup:
            times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--batch", type=int, default=128)
    parser.add_argument("--reps", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(1)
    b = args.batch
    obs = torch.rand(b, 9, 84, 84)
    encoder = Encoder()
    g = torch.randn(b, 50)

    def encoder_step(_):
        encoder.zero_grad(set_to_none=False)
        encoder(obs).backward(g)

    print(f"torch {torch.__version__} threads={args.threads} mkldnn={torch.backends.mkldnn.is_available()} "
          f"batch={b}: encoder forward+backward median {median_ms(encoder_step, args.reps):.1f} ms", flush=True)
    agent = SacAe()
    action, reward = torch.rand(b, 1) * 2 - 1, torch.rand(b, 1)
    next_obs, not_done = torch.rand(b, 9, 84, 84), torch.ones(b, 1)
    update_ms = median_ms(lambda step: agent.update(obs, action, reward, next_obs, not_done, step), args.reps)
    print(f"torch threads={args.threads} batch={b}: SAC+AE update median {update_ms:.1f} ms")


if __name__ == "__main__":
    main()
