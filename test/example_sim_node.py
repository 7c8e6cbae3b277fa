"""A sim node written only against docs/protocol.md and the dexr_msgs messages: it steps a plain
gymnasium env (no dexr_ros.core import) so that the learner and policy train through it.

A user replaces `gym.make(...)` and `env.step` with their simulator or robot driver.
"""
import time

import gymnasium as gym
import numpy as np
from dexr_msgs.msg import Action, EpisodeSummary, LearnerStatus, Observation, Transition
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dexr_ros.security.auth import AuthError, Keyring   # the page's reference signer

STEP = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
TRANSITIONS = QoSProfile(depth=256, reliability=ReliabilityPolicy.RELIABLE)
EVENTS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ExampleSim(Node):
    def __init__(self, env_id='Pendulum-v1', key_dir=None, max_lag=4, resend_period=1.0,
                 **kwargs):
        super().__init__('sim', **kwargs)
        self.env = gym.make(env_id)
        self.high = self.env.action_space.high.astype(np.float32)
        # Actor 0's HMAC key signs what it sends; the learner's public key checks its status.
        self.signer = Keyring.from_dir(key_dir, 'actor', [0]) if key_dir else Keyring()
        self.max_lag, self.resend_period = max_lag, resend_period
        self.obs_pub = self.create_publisher(Observation, 'observation', STEP)
        self.transition_pub = self.create_publisher(Transition, '/transition', TRANSITIONS)
        self.episode_pub = self.create_publisher(EpisodeSummary, '/episode', EVENTS)
        self.create_subscription(Action, 'action', self.on_action, STEP)
        self.create_subscription(LearnerStatus, '/learner_status', self.on_status, LATCHED)
        self.create_timer(0.2, self.on_timer)
        self.obs, _ = self.env.reset(seed=0)
        self.episode = self.step = self.actor_steps = self.processed = 0
        self.ep_return, self.ep_len, self.ext_steps, self.switched = 0.0, 0, 0, False
        self.awaiting = False
        self.last_sent, self.last_transition, self.blocked_since = 0.0, None, None
        self.refused = 0

    def publish(self, pub, msg):
        msg.stamp = self.get_clock().now().to_msg()
        pub.publish(self.signer.sign(msg))

    def offer(self):
        if self.actor_steps - self.processed > self.max_lag:      # lockstep
            self.blocked_since = self.blocked_since or time.monotonic()
            return
        self.blocked_since = None
        msg = Observation(actor_id=0, episode=self.episode, step=self.step)
        msg.observation = np.asarray(self.obs, np.float32).tolist()
        self.publish(self.obs_pub, msg)
        self.awaiting, self.last_sent = True, time.monotonic()

    def on_action(self, msg):
        try:
            self.signer.check(msg)
        except AuthError:
            self.refused += 1
            return
        action = np.asarray(msg.action, np.float32)
        if msg.actor_id != 0 or action.shape != self.high.shape or not np.all(
                np.isfinite(action)) or np.any(np.abs(action) > self.high):
            self.refused += 1
            return
        if not self.awaiting or (msg.episode, msg.step) != (self.episode, self.step):
            return                                    # an answer to a re-sent observation
        self.awaiting = False
        next_obs, reward, terminated, truncated, _ = self.env.step(action)
        self.actor_steps += 1
        t = Transition(actor_id=0, episode=self.episode, step=self.step,
                       actor_steps=self.actor_steps, reward=float(reward),
                       terminated=bool(terminated), truncated=bool(truncated),
                       phase=msg.phase, policy_version=msg.policy_version)
        t.observation = np.asarray(self.obs, np.float32).tolist()
        t.action = action.tolist()
        t.next_observation = np.asarray(next_obs, np.float32).tolist()
        self.publish(self.transition_pub, t)
        self.last_transition = t
        self.ep_return += float(reward)
        self.ep_len += 1
        if msg.phase == 1:
            self.switched = True
        elif not self.switched:
            self.ext_steps += 1
        if terminated or truncated:
            self.publish(self.episode_pub, EpisodeSummary(
                actor_id=0, episode=self.episode, actor_steps=self.actor_steps,
                episode_return=self.ep_return, length=self.ep_len, success=False,
                ext_steps=self.ext_steps, switched=self.switched))
            self.obs, _ = self.env.reset()
            self.episode, self.step = self.episode + 1, 0
            self.ep_return, self.ep_len, self.ext_steps, self.switched = 0.0, 0, 0, False
        else:
            self.obs, self.step = next_obs, self.step + 1
        self.offer()

    def on_status(self, msg):
        try:
            self.signer.check(msg)
        except AuthError:
            self.refused += 1
            return
        for actor_id, steps in zip(msg.actor_ids, msg.actor_processed_steps):
            if actor_id == 0:
                self.processed = int(steps)
        if self.blocked_since is not None:
            self.offer()

    def on_timer(self):
        now = time.monotonic()
        if self.actor_steps == 0 and not self.awaiting:
            if self.transition_pub.get_subscription_count() > 0:  # a learner listens
                self.offer()
        elif self.awaiting and now - self.last_sent > self.resend_period:
            self.offer()                                          # the policy missed it
        elif self.blocked_since and self.last_transition is not None \
                and now - self.blocked_since > self.resend_period:
            self.publish(self.transition_pub, self.last_transition)
            self.blocked_since = now
