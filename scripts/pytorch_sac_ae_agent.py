#!/usr/bin/python3
"""A PyTorch SAC+AE agent with pytorch_sac_ae's semantics, learning from ntk_sac's sim_node camera
in lockstep: the reference learner for ntk_sac's pixel agent (`ntk_sac train --pixels`).

SAC+AE as scripts/pytorch_sac_ae.py has it (pytorch_sac_ae's modules, initialisation, update
schedule and losses), with pytorch_sac_ae's loop: frames stacked 3 deep (an episode's first frame
repeated), `num_seed_steps` uniform actions and then, at that step, as many updates at once, then
one an agent step; evaluations deterministic (tanh(mu)).

  roslaunch ntk_sac pytorch_reference_pixels.launch task:=cartpole_swingup action_repeat:=8 \
      steps:=12500 seed:=1 out:=/tmp/torch_pixels_s1
Writes OUT/eval.csv with the columns of `ntk_sac train` (step, mean_return, return_1..E); steps
are agent steps (frames), each action_repeat control steps. Needs python3-torch and python3-rospy.
"""
import collections
import os
import sys

import numpy as np
import rospy
from sensor_msgs.msg import Image

sys.path.insert(0, os.path.dirname(os.path.realpath(__file__)))  # also through catkin's relay
from pytorch_sac_ae import SacAe  # noqa: E402
from pytorch_sac_agent import Node, Replay  # noqa: E402


class PixelNode(Node):
    """Node's lockstep, evaluation and budget logic; observations are the camera's frame stacks.
    Observations are answered in order, each once the frame of its stamp has arrived (either may
    come first; with auto_reset an episode's last observation, which needs no action but whose
    frame ends the last transition, is followed at once by the next episode's first)."""

    def __init__(self):
        self.image_size = rospy.get_param("~image_size", 84)
        self.frame_stack = rospy.get_param("~frame_stack", 3)
        self.settings = {"hidden": [int(h) for h in rospy.get_param("~hidden", [1024, 1024])],
                         "feature_dim": rospy.get_param("~feature_dim", 50)}
        self.frames = collections.deque(maxlen=self.frame_stack)
        self.images = collections.deque(maxlen=32)  # a resent observation finds its frame here
        self.pending = collections.deque()  # observations waiting for their frames, in order
        super().__init__()
        rospy.Subscriber("camera/image_raw", Image, self.on_image, queue_size=10, tcp_nodelay=True)

    def run_settings(self):
        return dict(super().run_settings(), image_size=self.image_size,
                    frame_stack=self.frame_stack, **self.settings)

    def make_agent(self, info):
        shape = (3 * self.frame_stack, self.image_size, self.image_size)
        return (SacAe(shape, info.action_dim, self.settings, self.seed_steps, self.seed),
                Replay(shape, info.action_dim, self.steps, np.uint8))

    def learn(self, step):
        self.agent.update(*self.buf.sample(self.batch_size), step)

    def on_obs(self, msg):
        with self.lock:
            if self.agent is not None and not self.finished:
                self.pending.append(msg)
                self.drain()

    def on_image(self, msg):
        n = self.image_size
        with self.lock:
            if self.finished:
                return
            if msg.width != n or msg.height != n or msg.encoding != "rgb8" or len(msg.data) != 3 * n * n:
                rospy.logfatal("pytorch_sac_ae_agent: a %dx%d %s frame; this agent needs %dx%d "
                               "rgb8 (image_size; sim_node's image_width and image_height)",
                               msg.width, msg.height, msg.encoding, n, n)
                self.finish("a frame of the wrong size")
                return
            self.images.append(msg)
            self.drain()

    def drain(self):
        while self.pending and not self.finished:
            msg = self.pending[0]
            if self.resend(msg):
                self.pending.popleft()
                continue
            image = next((i for i in self.images if i.header.stamp == msg.header.stamp), None)
            if image is None:
                return
            self.pending.popleft()
            self.answer(msg, image)

    def answer(self, msg, image):
        frame = np.frombuffer(image.data, np.uint8).reshape(self.image_size, self.image_size, 3)
        frame = frame.transpose(2, 0, 1)
        if msg.step == 0:  # a new episode: its first frame fills the stack
            self.frames.extend([frame] * self.frame_stack)
        else:
            self.frames.append(frame)
        self.handle(msg, np.concatenate(self.frames, axis=0))


if __name__ == "__main__":
    rospy.init_node("pytorch_sac_ae_agent")
    PixelNode()
    rospy.spin()
