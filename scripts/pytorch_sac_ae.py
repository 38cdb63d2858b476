"""pytorch_sac_ae's modules and its SAC+AE update in PyTorch, written for ntk_sac from the facts of
pytorch_sac_ae (Yarats et al. 2021, "Improving sample efficiency in model-free reinforcement
learning from images"; encoder.py, decoder.py, sac_ae.py), with its module names (encoder.convs.N,
encoder.fc, encoder.ln; Critic.Q1/Q2.trunk; Actor.trunk; PixelDecoder.fc, deconvs.N), so that
ntk_sac's pixel checkpoints load into them with strict=True.

Used by scripts/load_pytorch_sac_ae.py (checkpoints), scripts/pytorch_sac_ae_agent.py (the
reference learner on sim_node) and bench/pytorch_pixels.py (the speed comparison).
"""
import math

import torch
import torch.nn.functional as F
from torch import nn


def conv_out(size, strides):
    for s in strides:
        size = (size - 3) // s + 1
    return size


class PixelEncoder(nn.Module):
    """encoder.py: convs (3x3, the first of stride 2), fc, LayerNorm, tanh; obs / 255 first."""

    def __init__(self, obs_shape, feature_dim, strides, num_filters):
        super().__init__()
        self.convs = nn.ModuleList([nn.Conv2d(obs_shape[0], num_filters, 3, stride=strides[0])])
        for s in strides[1:]:
            self.convs.append(nn.Conv2d(num_filters, num_filters, 3, stride=s))
        out = conv_out(obs_shape[-1], strides)
        self.fc = nn.Linear(num_filters * out * out, feature_dim)
        self.ln = nn.LayerNorm(feature_dim)

    def forward(self, obs, detach=False):
        h = obs / 255.
        for conv in self.convs:
            h = torch.relu(conv(h))
        h = h.reshape(h.size(0), -1)
        if detach:
            h = h.detach()
        return torch.tanh(self.ln(self.fc(h)))


def trunk(inputs, hidden, outputs):
    layers, width = [], inputs
    for h in hidden:
        layers += [nn.Linear(width, h), nn.ReLU()]
        width = h
    layers.append(nn.Linear(width, outputs))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """sac_ae.py Actor: encoder, trunk -> (mu, log_std), log_std squashed into [min, max]."""

    def __init__(self, obs_shape, action_dim, hidden, feature_dim, strides, num_filters,
                 log_std_min, log_std_max):
        super().__init__()
        self.encoder = PixelEncoder(obs_shape, feature_dim, strides, num_filters)
        self.trunk = trunk(feature_dim, hidden, 2 * action_dim)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def forward(self, obs, noise, detach_encoder=False):
        mu, log_std = self.trunk(self.encoder(obs, detach=detach_encoder)).chunk(2, dim=-1)
        log_std = torch.tanh(log_std)
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (log_std + 1)
        pi = mu + noise * log_std.exp()  # noise: sac_ae.py draws it as torch.randn_like(mu)
        log_pi = (-0.5 * noise.pow(2) - log_std).sum(-1, keepdim=True) \
            - 0.5 * math.log(2 * math.pi) * noise.size(-1)
        mu, pi = torch.tanh(mu), torch.tanh(pi)
        log_pi = log_pi - torch.log(F.relu(1 - pi.pow(2)) + 1e-6).sum(-1, keepdim=True)
        return mu, pi, log_pi


class QFunction(nn.Module):
    def __init__(self, obs_dim, action_dim, hidden):
        super().__init__()
        self.trunk = trunk(obs_dim + action_dim, hidden, 1)

    def forward(self, obs, action):
        return self.trunk(torch.cat([obs, action], dim=1))


class Critic(nn.Module):
    def __init__(self, obs_shape, action_dim, hidden, feature_dim, strides, num_filters):
        super().__init__()
        self.encoder = PixelEncoder(obs_shape, feature_dim, strides, num_filters)
        self.Q1 = QFunction(feature_dim, action_dim, hidden)
        self.Q2 = QFunction(feature_dim, action_dim, hidden)

    def forward(self, obs, action, detach_encoder=False):
        h = self.encoder(obs, detach=detach_encoder)
        return self.Q1(h, action), self.Q2(h, action)


class PixelDecoder(nn.Module):
    """decoder.py: fc, reshape, transposed convs mirroring the encoder, no final activation."""

    def __init__(self, obs_shape, feature_dim, strides, num_filters):
        super().__init__()
        self.num_filters, self.out_dim = num_filters, conv_out(obs_shape[-1], strides)
        self.fc = nn.Linear(feature_dim, num_filters * self.out_dim * self.out_dim)
        self.deconvs = nn.ModuleList(
            [nn.ConvTranspose2d(num_filters, num_filters, 3, stride=s) for s in strides[:0:-1]])
        out_pad = (obs_shape[-1] - 3) % strides[0]  # 1 for 84 at stride 2, as sac_ae's
        self.deconvs.append(nn.ConvTranspose2d(num_filters, obs_shape[0], 3, stride=strides[0],
                                               output_padding=out_pad))

    def forward(self, h):
        deconv = torch.relu(self.fc(h)).view(-1, self.num_filters, self.out_dim, self.out_dim)
        for layer in self.deconvs[:-1]:
            deconv = torch.relu(layer(deconv))
        return self.deconvs[-1](deconv)


def weight_init(module):
    """Linear: orthogonal, zero bias; (transposed) 3x3 convolutions: zero but for an orthogonal
    kernel centre with ReLU's gain."""
    if isinstance(module, torch.nn.Linear):
        torch.nn.init.orthogonal_(module.weight)
        torch.nn.init.zeros_(module.bias)
    elif isinstance(module, (torch.nn.Conv2d, torch.nn.ConvTranspose2d)):
        with torch.no_grad():
            module.weight.zero_()
            module.bias.zero_()
            centre = module.weight.size(2) // 2
            torch.nn.init.orthogonal_(module.weight[:, :, centre, centre],
                                      torch.nn.init.calculate_gain("relu"))


def soft_update(net, target, tau):
    with torch.no_grad():
        for p, q in zip(net.parameters(), target.parameters()):
            q.mul_(1 - tau).add_(tau * p)


class SacAe:
    """sac_ae.py SacAeAgent: the networks, their optimisers and one update on a batch."""

    def __init__(self, obs_shape, action_dim, settings, init_steps, seed):
        """settings: hidden (trunk widths), feature_dim; init_steps: uniform-action steps."""
        torch.manual_seed(seed)
        hidden, features = settings["hidden"], settings["feature_dim"]
        strides, filters = [2, 1, 1, 1], 32
        self.critic = Critic(obs_shape, action_dim, hidden, features, strides, filters)
        self.critic_target = Critic(obs_shape, action_dim, hidden, features, strides, filters)
        self.actor = Actor(obs_shape, action_dim, hidden, features, strides, filters, -10.0, 2.0)
        self.decoder = PixelDecoder(obs_shape, features, strides, filters)
        for module in (self.critic, self.actor, self.decoder):
            module.apply(weight_init)
        self.critic_target.load_state_dict(self.critic.state_dict())
        for mine, theirs in zip(self.actor.encoder.convs, self.critic.encoder.convs):
            mine.weight, mine.bias = theirs.weight, theirs.bias  # tied: the same tensors
        self.log_alpha = torch.tensor(math.log(0.1), requires_grad=True)
        self.target_entropy = -float(action_dim)
        lr = 1e-3
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=lr, betas=(0.9, 0.999))
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=lr, betas=(0.9, 0.999))
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=1e-4, betas=(0.5, 0.999))
        self.encoder_opt = torch.optim.Adam(self.critic.encoder.parameters(), lr=lr)
        self.decoder_opt = torch.optim.Adam(self.decoder.parameters(), lr=lr, weight_decay=1e-7)
        self.init_steps, self.action_dim = init_steps, action_dim

    def act(self, obs, deterministic):
        with torch.no_grad():
            o = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)  # one stack of bytes
            mu, pi, _ = self.actor(o, torch.randn(1, self.action_dim))
            return (mu if deterministic else pi).clamp(-1, 1)[0].numpy()

    def updates_at(self, step):
        """pytorch_sac_ae's train.py: at the first step after the seed steps, that many updates."""
        return self.init_steps if step == self.init_steps else 1

    def update(self, obs, action, reward, next_obs, step):
        """One update at training step `step` on a batch: frame stacks as floats in [0, 255]."""
        noise = lambda: torch.randn(obs.size(0), self.action_dim)  # noqa: E731
        alpha = self.log_alpha.exp()
        with torch.no_grad():
            _, next_pi, next_log_pi = self.actor(next_obs, noise())
            tq1, tq2 = self.critic_target(next_obs, next_pi)
            target = reward + 0.99 * (torch.min(tq1, tq2) - alpha * next_log_pi)  # DMC: no ends
        q1, q2 = self.critic(obs, action)
        critic_loss = F.mse_loss(q1, target) + F.mse_loss(q2, target)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        if step % 2 == 0:
            _, pi, log_pi = self.actor(obs, noise(), detach_encoder=True)
            aq1, aq2 = self.critic(obs, pi, detach_encoder=True)
            actor_loss = (alpha.detach() * log_pi - torch.min(aq1, aq2)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            alpha_loss = (self.log_alpha.exp() * (-log_pi - self.target_entropy).detach()).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            soft_update(self.critic.Q1, self.critic_target.Q1, 0.01)
            soft_update(self.critic.Q2, self.critic_target.Q2, 0.01)
            soft_update(self.critic.encoder, self.critic_target.encoder, 0.05)
        h = self.critic.encoder(obs)
        five_bits = torch.floor(obs / 8) / 32 + torch.rand_like(obs) / 32 - 0.5
        loss = F.mse_loss(self.decoder(h), five_bits) + 1e-6 * (0.5 * h.pow(2).sum(1)).mean()
        self.encoder_opt.zero_grad()
        self.decoder_opt.zero_grad()
        loss.backward()
        self.encoder_opt.step()
        self.decoder_opt.step()
