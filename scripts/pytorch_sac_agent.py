#!/usr/bin/python3
"""A PyTorch SAC agent with pytorch_sac's semantics, driving ntk_sac's sim_node in lockstep.

The reference learner for ntk_sac's own SAC: the same task, through the same simulator, learned by
an independent implementation in PyTorch (written for this package from the facts of pytorch_sac:
double-Q critic on concat(obs, action), tanh-squashed Gaussian actor with log_std in [-5, 2],
learnable temperature, target critic tau every 2 steps, seed steps, one update per step before the
environment step, deterministic evaluation with tanh(mu)). If both learn alike, a learning target
that ntk_sac misses is a property of the settings, not of ntk_sac's SAC.

  roslaunch ntk_sac pytorch_reference.launch task:=cartpole_balance steps:=30000 seed:=1 \
      out:=/tmp/torch_balance_s1
Writes OUT/eval.csv with the columns of `ntk_sac train` (step, mean_return, return_1..E).
Needs Debian's python3-torch and python3-rospy.
"""
import math
import os
import time

import numpy as np
import rospy
import torch
import torch.nn.functional as F

from ntk_sac.msg import Action, Observation, TaskInfo
from ntk_sac.srv import Reset


def mlp(inputs, hidden, outputs):
    layers, width = [], inputs
    for h in hidden:
        layers += [torch.nn.Linear(width, h), torch.nn.ReLU()]
        width = h
    layers.append(torch.nn.Linear(width, outputs))
    net = torch.nn.Sequential(*layers)
    for m in net:
        if isinstance(m, torch.nn.Linear):
            torch.nn.init.orthogonal_(m.weight)
            torch.nn.init.zeros_(m.bias)
    return net


class Sac:
    def __init__(self, obs_dim, act_dim, hidden, batch, seed):
        torch.manual_seed(seed)
        self.q1, self.q2 = mlp(obs_dim + act_dim, hidden, 1), mlp(obs_dim + act_dim, hidden, 1)
        self.q1_t, self.q2_t = mlp(obs_dim + act_dim, hidden, 1), mlp(obs_dim + act_dim, hidden, 1)
        self.q1_t.load_state_dict(self.q1.state_dict())
        self.q2_t.load_state_dict(self.q2.state_dict())
        self.actor = mlp(obs_dim, hidden, 2 * act_dim)
        self.log_alpha = torch.tensor(math.log(0.1), requires_grad=True)
        self.target_entropy = -float(act_dim)
        critic_params = list(self.q1.parameters()) + list(self.q2.parameters())
        self.critic_opt = torch.optim.Adam(critic_params, lr=1e-4, betas=(0.9, 0.999))
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=1e-4, betas=(0.9, 0.999))
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=1e-4, betas=(0.9, 0.999))
        self.batch, self.discount, self.tau = batch, 0.99, 0.005

    def dist(self, obs):
        mu, raw = self.actor(obs).chunk(2, dim=-1)
        log_std = -5.0 + 0.5 * 7.0 * (torch.tanh(raw) + 1.0)
        return mu, log_std.exp()

    def sample(self, obs):
        """Reparameterised a = tanh(u), u ~ N(mu, std), and log pi(a) summed over dimensions."""
        mu, std = self.dist(obs)
        u = mu + std * torch.randn_like(mu)
        log_n = -0.5 * ((u - mu) / std) ** 2 - std.log() - 0.5 * math.log(2 * math.pi)
        log_det = 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))
        return torch.tanh(u), (log_n - log_det).sum(-1, keepdim=True)

    def act(self, obs, deterministic):
        with torch.no_grad():
            o = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0)
            a = torch.tanh(self.dist(o)[0]) if deterministic else self.sample(o)[0]
            return a.clamp(-1, 1)[0].numpy()

    def updates_at(self, step):
        """Updates at training step `step` once the seed steps are over: one a step."""
        return 1

    def update(self, buf, step):
        obs, act, rew, nxt = buf.sample(self.batch)
        alpha = self.log_alpha.exp()
        with torch.no_grad():
            a2, logp2 = self.sample(nxt)
            x2 = torch.cat([nxt, a2], -1)
            v = torch.min(self.q1_t(x2), self.q2_t(x2)) - alpha * logp2
            y = rew + self.discount * v  # DMC: never terminal, always bootstrap
        x = torch.cat([obs, act], -1)
        critic_loss = F.mse_loss(self.q1(x), y) + F.mse_loss(self.q2(x), y)
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()

        a, logp = self.sample(obs)
        xa = torch.cat([obs, a], -1)
        actor_loss = (alpha.detach() * logp - torch.min(self.q1(xa), self.q2(xa))).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        alpha_loss = (self.log_alpha.exp() * (-logp - self.target_entropy).detach()).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()

        if step % 2 == 0:
            with torch.no_grad():
                for net, tgt in ((self.q1, self.q1_t), (self.q2, self.q2_t)):
                    for p, pt in zip(net.parameters(), tgt.parameters()):
                        pt.mul_(1 - self.tau).add_(self.tau * p)


class Replay:
    """Transitions; observations of shape obs_shape as obs_type (pixels: frame stacks as bytes,
    as pytorch_sac_ae's buffer keeps them)."""

    def __init__(self, obs_shape, act_dim, capacity, obs_type=np.float32):
        self.obs = np.zeros((capacity,) + tuple(obs_shape), obs_type)
        self.nxt = np.zeros((capacity,) + tuple(obs_shape), obs_type)
        self.act = np.zeros((capacity, act_dim), np.float32)
        self.rew = np.zeros((capacity, 1), np.float32)
        self.size = 0

    def sample(self, n):
        """n transitions drawn uniformly (with replacement): obs, action, reward, next_obs."""
        idx = np.random.randint(0, self.size, size=n)
        return tuple(torch.as_tensor(x[idx], dtype=torch.float32)
                     for x in (self.obs, self.act, self.rew, self.nxt))

    def add(self, o, a, r, o2):
        i = self.size
        self.obs[i], self.act[i], self.rew[i], self.nxt[i] = o, a, r, o2
        self.size += 1


class Node:
    def __init__(self):
        self.steps = rospy.get_param("~steps", 30000)
        self.seed_steps = rospy.get_param("~num_seed_steps", 5000)
        self.eval_every = rospy.get_param("~eval_every", 5000)
        self.eval_episodes = rospy.get_param("~eval_episodes", 10)
        self.hidden = [int(h) for h in rospy.get_param("~hidden", [256, 256])]
        self.batch_size = rospy.get_param("~batch", 256)
        self.seed = rospy.get_param("~seed", 1)
        self.out = rospy.get_param("~out", "/tmp/pytorch_sac")
        torch.set_num_threads(rospy.get_param("~threads", 1))
        np.random.seed(self.seed)
        os.makedirs(self.out, exist_ok=True)
        self.csv = open(os.path.join(self.out, "eval.csv"), "w")
        self.csv.write("step,mean_return," +
                       ",".join("return_%d" % (e + 1) for e in range(self.eval_episodes)) + "\n")
        self.agent = self.buf = None
        self.step = 0          # training steps taken
        self.prev = None       # (obs, action) awaiting its reward and next observation
        self.evaluating = 0    # evaluation episodes still to run
        self.eval_returns, self.ret = [], 0.0
        self.next_eval = self.eval_every  # evaluate after the episode in which step passes it
        self.answered, self.last_action = None, None  # the last observation answered, and how
        self.finished = False
        self.start = time.time()
        self.pub = rospy.Publisher("action", Action, queue_size=10)
        rospy.Subscriber("task_info", TaskInfo, self.on_info, queue_size=1)
        rospy.Subscriber("observation", Observation, self.on_obs, queue_size=10, tcp_nodelay=True)

    def make_agent(self, info):
        """The learner and its replay buffer for the simulator's task."""
        return (Sac(info.obs_dim, info.action_dim, self.hidden, self.batch_size, self.seed),
                Replay((info.obs_dim,), info.action_dim, self.steps))

    def on_info(self, msg):
        if self.agent is None:
            self.agent, self.buf = self.make_agent(msg)
            self.act_dim = msg.action_dim

    def on_obs(self, msg):
        if self.agent is not None and not self.finished and not self.resend(msg):
            self.handle(msg, np.asarray(msg.observation, np.float32))

    def resend(self, msg):
        """sim_node resends an observation it got no action for (resend_period): answer again."""
        if (msg.episode, msg.step) != self.answered:
            return False
        self.pub.publish(self.last_action)
        return True

    def handle(self, msg, obs):
        """Answers observation `msg` (whose agent observation is `obs`) and learns."""
        if msg.step > 0:
            self.ret += msg.reward
            if not self.evaluating and self.prev is not None:
                self.buf.add(self.prev[0], self.prev[1], msg.reward, obs)
        if msg.episode_over:
            self.episode_end()
            return
        if not self.evaluating and self.step >= self.steps:
            # The budget ends inside an episode (steps not a multiple of its length): cut it, as
            # `ntk_sac train` does, and start the evaluation episodes with a reset (lockstep
            # sim_node would otherwise wait for this step's action forever).
            self.episode_end()
            if not self.finished:
                self.reset_simulator()
            return
        updates, step = 0, self.step
        if self.evaluating:
            action = self.agent.act(obs, True)
        else:
            if self.step < self.seed_steps:
                action = np.random.uniform(-1, 1, self.act_dim).astype(np.float32)
            else:
                action = self.agent.act(obs, False)
                updates = self.agent.updates_at(self.step)
            self.prev = (obs, action)
            self.step += 1
        self.answered = (msg.episode, msg.step)
        self.last_action = Action(episode=msg.episode, step=msg.step, action=action.tolist())
        # The action is chosen before the updates (pytorch_sac's order); published first, the
        # simulator steps while the agent learns.
        self.pub.publish(self.last_action)
        for _ in range(updates):
            self.learn(step)

    def learn(self, step):
        """One update at training step `step`."""
        self.agent.update(self.buf, step)

    def reset_simulator(self):
        rospy.wait_for_service("reset", timeout=30)
        response = rospy.ServiceProxy("reset", Reset)()
        if not response.success:
            rospy.logfatal("pytorch_sac_agent: could not reset the simulator: %s", response.message)
            self.finish("the simulator refused the reset")

    def finish(self, why):
        self.finished = True
        self.csv.close()
        rospy.signal_shutdown(why)

    def episode_end(self):
        self.prev = None
        if self.evaluating:
            self.eval_returns.append(self.ret)
            self.evaluating -= 1
            if not self.evaluating:
                r = self.eval_returns
                self.csv.write("%d,%.4f,%s\n" % (self.step, np.mean(r), ",".join("%.4f" % x for x in r)))
                self.csv.flush()
                rospy.loginfo("pytorch_sac_agent: step %d eval %.1f (%.0f s)", self.step, np.mean(r),
                              time.time() - self.start)
                self.eval_returns = []
                if self.step >= self.steps:
                    self.finish("done")
        elif self.step >= self.next_eval or self.step >= self.steps:
            self.evaluating = self.eval_episodes
            while self.next_eval <= self.step:
                self.next_eval += self.eval_every
            if not self.evaluating and self.step >= self.steps:
                self.finish("done")
        self.ret = 0.0


if __name__ == "__main__":
    rospy.init_node("pytorch_sac_agent")
    Node()
    rospy.spin()
