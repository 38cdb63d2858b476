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
After each evaluation, and on shutdown (roslaunch's SIGINT, Ctrl-C), the whole learner is saved in
OUT (resume.pt: networks, optimisers, counters, generator states; replay/: the transitions since
the previous save); started again on the same OUT, the agent goes on from there (the simulator
starts a new episode, so later episodes start from other states than an uninterrupted run's; the
first one ends where the saved episode would have, so evaluations keep their steps; an evaluation
cut by the shutdown is run again first). Needs Debian's python3-torch and python3-rospy.
"""
import math
import os
import sys
import threading
import time

import numpy as np
import rospy
import torch
import torch.nn.functional as F

from ntk_sac.msg import Action, Observation, TaskInfo
from ntk_sac.srv import Reset

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # also through catkin's relay
from ntk_sac_torch import SquashedNormal  # noqa: E402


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
        pi = SquashedNormal(*self.dist(obs))
        a = pi.rsample()
        return a, pi.log_prob(a).sum(-1, keepdim=True)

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


def learner_state(learner):
    """Every module, optimiser and tensor of a learner (Sac, SacAe), by attribute name."""
    state = {}
    for name, value in vars(learner).items():
        if isinstance(value, (torch.nn.Module, torch.optim.Optimizer)):
            state[name] = value.state_dict()
        elif isinstance(value, torch.Tensor):
            state[name] = value.detach().clone()
    return state


def load_learner_state(learner, state):
    """The inverse of learner_state, in place: tied and optimised tensors stay the same objects."""
    for name, value in state.items():
        mine = getattr(learner, name)
        if isinstance(mine, torch.Tensor):
            with torch.no_grad():
                mine.copy_(value)
        else:
            mine.load_state_dict(value)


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

    def save(self, path, begin):
        """Transitions [begin, size) to the .npz file `path`."""
        part = slice(begin, self.size)
        np.savez(path, obs=self.obs[part], nxt=self.nxt[part], act=self.act[part], rew=self.rew[part])

    def load(self, path):
        """Appends the transitions of a file that `save` wrote."""
        with np.load(path) as part:
            n = len(part["act"])
            for key in ("obs", "nxt", "act", "rew"):
                getattr(self, key)[self.size:self.size + n] = part[key]
            self.size += n


class Node:
    def __init__(self):
        # rospy calls each subscriber's callbacks in a thread of its own, and the shutdown hook in
        # another: one lock keeps the learner whole; reentrant, as finish() runs the hook inside.
        self.lock = threading.RLock()
        self.steps = rospy.get_param("~steps", 30000)
        self.seed_steps = rospy.get_param("~num_seed_steps", 5000)
        self.eval_every = rospy.get_param("~eval_every", 5000)
        self.eval_episodes = rospy.get_param("~eval_episodes", 10)
        self.hidden = [int(h) for h in rospy.get_param("~hidden", [256, 256])]
        self.batch_size = rospy.get_param("~batch", 256)
        self.seed = rospy.get_param("~seed", 1)
        self.out = rospy.get_param("~out", "/tmp/pytorch_sac")
        self.progress_seconds = rospy.get_param("~progress_seconds", 60.0)
        torch.set_num_threads(rospy.get_param("~threads", 1))
        np.random.seed(self.seed)
        os.makedirs(os.path.join(self.out, "replay"), exist_ok=True)
        self.agent = self.buf = None
        self.step = 0          # training steps taken
        self.prev = None       # (obs, action) awaiting its reward and next observation
        self.episode_step = 0  # training steps into the current episode
        self.cut_after = None  # resumed mid-episode: that episode's steps left (see handle)
        self.evaluating = 0    # evaluation episodes still to run
        self.eval_returns, self.ret = [], 0.0
        self.next_eval = self.eval_every  # evaluate after the episode in which step passes it
        self.answered, self.last_action = None, None  # the last observation answered, and how
        self.finished = False
        self.start, self.elapsed_before = time.time(), 0.0  # wall time, and that of earlier runs
        self.last_progress, self.updates = self.start, 0  # the last progress line; updates since
        self.resume_file = os.path.join(self.out, "resume.pt")
        self.saved = torch.load(self.resume_file) if os.path.exists(self.resume_file) else None
        self.csv = None  # eval.csv, opened once the simulator's task is known
        self.pub = rospy.Publisher("action", Action, queue_size=10)
        rospy.Subscriber("task_info", TaskInfo, self.on_info, queue_size=1)
        rospy.Subscriber("observation", Observation, self.on_obs, queue_size=10, tcp_nodelay=True)
        rospy.on_shutdown(self.on_shutdown)

    def run_settings(self):
        """What a resumed run must share with the run it continues (steps may grow)."""
        return {"seed": self.seed, "num_seed_steps": self.seed_steps, "hidden": self.hidden,
                "batch": self.batch_size, "eval_every": self.eval_every,
                "eval_episodes": self.eval_episodes}

    def make_agent(self, info):
        """The learner and its replay buffer for the simulator's task."""
        return (Sac(info.obs_dim, info.action_dim, self.hidden, self.batch_size, self.seed),
                Replay((info.obs_dim,), info.action_dim, self.steps))

    def open_csv(self):
        """eval.csv: new, or on resume its rows up to the saved step (later ones are redone)."""
        path = os.path.join(self.out, "eval.csv")
        header = "step,mean_return," + ",".join(
            "return_%d" % (e + 1) for e in range(self.eval_episodes)) + "\n"
        rows = []
        if self.saved is not None and os.path.exists(path):
            rows = [r for r in open(path).readlines()[1:] if int(r.split(",")[0]) <= self.saved["step"]]
        self.csv = open(path, "w")
        self.csv.write(header + "".join(rows))
        self.csv.flush()

    def on_info(self, msg):
        # Under the lock: an observation arriving meanwhile waits until the learner is whole
        # (made and resumed: its step, episode step and generators), never acts on half of it.
        with self.lock:
            if self.agent is not None:
                return
            self.act_dim = msg.action_dim
            task = {"task": msg.task, "obs_dim": msg.obs_dim, "action_dim": msg.action_dim}
            if self.saved is not None:
                theirs = dict(self.saved["settings"], **self.saved["task"])
                ours = dict(self.run_settings(), **task)
                differ = sorted(k for k in ours if theirs.get(k) != ours[k])
                if differ:
                    rospy.logfatal("pytorch_sac_agent: %s holds a run with other %s (%s, here %s): "
                                   "use another out", self.resume_file, ", ".join(differ),
                                   [theirs.get(k) for k in differ], [ours[k] for k in differ])
                    self.finish("a different run in out")
                    return
            self.task = task
            self.episode_length = msg.episode_length
            self.open_csv()
            self.agent, self.buf = self.make_agent(msg)
            if self.saved is not None:
                self.resume(self.saved)

    def resume(self, saved):
        if saved["step"] >= self.steps:
            rospy.loginfo("pytorch_sac_agent: %s is a finished run of %d steps", self.out, saved["step"])
            self.finish("done")
            return
        load_learner_state(self.agent, saved["learner"])
        try:
            for part in saved["replay_parts"]:
                self.buf.load(os.path.join(self.out, "replay", part))
        except (OSError, ValueError, KeyError) as e:
            rospy.logfatal("pytorch_sac_agent: the replay of %s cannot be read (%s): the run "
                           "cannot be resumed (use another out)", self.resume_file, e)
            self.finish("an unreadable replay")
            return
        if self.buf.size != saved["replay_size"]:
            rospy.logfatal("pytorch_sac_agent: %s/replay holds %d transitions, resume.pt %d: "
                           "the run cannot be resumed (use another out)", self.out, self.buf.size,
                           saved["replay_size"])
            self.finish("a cut replay")
            return
        self.step, self.next_eval = saved["step"], saved["next_eval"]
        if saved.get("evaluation_due"):  # saved on shutdown during an evaluation: run it again
            self.evaluating = self.eval_episodes
        if saved.get("episode_step", 0) > 0:  # saved on shutdown inside a training episode
            self.cut_after = self.episode_length - saved["episode_step"]
        self.elapsed_before = saved["elapsed"]
        torch.set_rng_state(saved["torch_rng"])
        np.random.set_state(saved["numpy_rng"])
        rospy.loginfo("pytorch_sac_agent: resumed at step %d from %s (%d transitions)", self.step,
                      self.resume_file, self.buf.size)

    def save(self):
        """The learner (after an evaluation, or on shutdown); the replay since the last save as
        one more part."""
        before = self.saved["replay_size"] if self.saved is not None else 0
        parts = self.saved["replay_parts"] if self.saved is not None else []
        if self.buf.size > before:
            parts = parts + ["%09d.npz" % before]
            self.buf.save(os.path.join(self.out, "replay", parts[-1]), before)
        self.saved = {"learner": learner_state(self.agent), "step": self.step,
                      "next_eval": self.next_eval, "replay_size": self.buf.size,
                      "replay_parts": parts,
                      "elapsed": self.elapsed(), "torch_rng": torch.get_rng_state(),
                      "numpy_rng": np.random.get_state(), "settings": self.run_settings(),
                      "task": self.task, "evaluation_due": self.evaluating > 0,
                      "episode_step": self.episode_step}
        torch.save(self.saved, self.resume_file + ".tmp")
        os.replace(self.resume_file + ".tmp", self.resume_file)

    def elapsed(self):
        return self.elapsed_before + time.time() - self.start

    def on_obs(self, msg):
        with self.lock:
            if self.agent is not None and not self.finished and not self.resend(msg):
                self.handle(msg, np.asarray(msg.observation, np.float32))

    def on_shutdown(self):
        """A shutdown before the budget's end (SIGINT): what was learned since the last save is
        saved, once the observation being handled is done with."""
        with self.lock:
            if self.agent is None or self.finished:
                return
            self.finished = True
            if self.saved is None or self.step > self.saved["step"]:
                self.save()
                rospy.loginfo("pytorch_sac_agent: saved at step %d on shutdown to %s%s", self.step,
                              self.resume_file, " (the evaluation will be run again)"
                              if self.evaluating else "")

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
        if not self.evaluating and self.cut_after is not None and self.episode_step >= self.cut_after:
            # The first episode after a resume mid-episode ends where the saved one would have,
            # so that later episodes, and the evaluations after them, fall on the steps of an
            # uninterrupted run.
            self.cut_after = None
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
            self.episode_step += 1
        self.answered = (msg.episode, msg.step)
        self.last_action = Action(episode=msg.episode, step=msg.step, action=action.tolist())
        # The action is chosen before the updates (pytorch_sac's order); published first, the
        # simulator steps while the agent learns.
        self.pub.publish(self.last_action)
        for _ in range(updates):
            self.learn(step)
            self.updates += 1
            self.progress()
        self.progress()

    def progress(self):
        """A line every progress_seconds: where the run is and how fast it updates."""
        now = time.time()
        if self.progress_seconds <= 0 or now - self.last_progress < self.progress_seconds:
            return
        rospy.loginfo("pytorch_sac_agent: step %d of %d%s, %.2f updates/s (%.0f s)", self.step,
                      self.steps, " (evaluating)" if self.evaluating else "",
                      self.updates / (now - self.last_progress), self.elapsed())
        self.last_progress, self.updates = now, 0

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
        if self.csv is not None:
            self.csv.close()
        rospy.signal_shutdown(why)

    def episode_end(self):
        self.prev = None
        self.episode_step = 0
        if self.evaluating:
            self.eval_returns.append(self.ret)
            self.evaluating -= 1
            if not self.evaluating:
                r = self.eval_returns
                self.csv.write("%d,%.4f,%s\n" % (self.step, np.mean(r), ",".join("%.4f" % x for x in r)))
                self.csv.flush()
                rospy.loginfo("pytorch_sac_agent: step %d eval %.1f (%.0f s)", self.step, np.mean(r),
                              self.elapsed())
                self.eval_returns = []
                self.save()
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
