"""sim node: owns one task env; publishes observations, steps on actions, publishes transitions.

Step protocol: publish Observation(episode, step) -> receive the Action for that same step ->
step the env -> publish the Transition (with the action's phase and policy version) -> if the
episode ended, publish an EpisodeSummary and reset -> offer the next Observation. Lockstep: the
next observation waits until the learner has processed this actor's transitions up to
`max_lag` steps behind. Anything lost is re-sent after `resend_period` seconds (observations
while waiting for an action; the last transition while waiting for the learner), and both
receivers treat repeats as repeats, so neither a lost message nor a restarted node stalls it.
"""
import time

import numpy as np
import torch
from dexr_msgs.msg import Action, EpisodeSummary, LearnerStatus, Observation, Transition
from rclpy.node import Node

from ..core.tasks import make_task, task_info
from . import qos
from .signing import SignedPublisher, checked, node_signer
from .diagnostics import Diagnostics
from .messages import Rejected, RejectCounter, check_action, to_f32
from .params import task_param, bool_param, float_param, int_param
from .spin import run_node


class SimNode(Node):
    def __init__(self, **kwargs):
        super().__init__('sim', **kwargs)
        self.task = task_param(self)
        self.actor_id = int_param(self, 'actor_id', 0, 'id of this actor pair', 0, 2 ** 31)
        seed = int_param(self, 'seed', 0, 'env seed (offset by actor_id)', 0)
        self.max_lag = int_param(self, 'max_lag', 4, 'lockstep: env steps the actor may run '
                                 'ahead of what the learner has processed', 0)
        self.lockstep = bool_param(self, 'lockstep', True, 'wait for the learner (max_lag)')
        self.subscribers = int_param(self, 'subscribers', 1, 'start once this many subscribe '
                                     'to the transitions and observations (2 with a recorder: '
                                     'the bag misses no step)', 1, 64)
        self.resend_period = float_param(self, 'resend_period', 1.0, 'seconds before a '
                                         'message that got no answer is sent again', 0.05, 60.0,
                                         read_only=True)
        horizon = int_param(self, 'horizon', 0, 'episode length limit (0: the task\'s own, '
                            'the paper\'s 1000 for its tasks)', 0)
        self.make_world(horizon or None)
        self.has_success = task_info(self.task).has_success
        self.act_dim = self.env.action_space.shape[0]
        self.max_action = self.env.action_space.high.astype(np.float32)
        self.reject = RejectCounter(self.get_logger())
        self.signer = node_signer(self, 'actor', [self.actor_id])
        self.repeats = 0

        self.obs_pub = SignedPublisher(
            self.create_publisher(Observation, 'observation', qos.STEP), self.signer)
        self.transition_pub = SignedPublisher(
            self.create_publisher(Transition, 'transition', qos.TRANSITION), self.signer)
        self.episode_pub = SignedPublisher(
            self.create_publisher(EpisodeSummary, 'episode', qos.EVENTS), self.signer)
        # This sim and, when the run is recorded, the recorder listen to the actions.
        self.action_topic = self.resolve_topic_name('action')
        self.create_subscription(Action, 'action', checked(
            self.signer, self.reject, 'action', self.on_action), qos.STEP)
        self.create_subscription(LearnerStatus, 'learner_status', checked(
            self.signer, self.reject, 'learner_status', self.on_status), qos.STATUS)
        self.create_timer(min(0.25, self.resend_period / 2), self.on_timer)
        self.diagnostics = Diagnostics(self, lambda: {
            'actor id': self.actor_id, 'actor steps': self.actor_steps,
            'episode': self.episode, 'learner processed': self.processed,
            'lag': self.actor_steps - self.processed,
            'blocked by lockstep': self.blocked_since is not None,
            'stale actions (answers to re-sent observations)': self.repeats}, self.reject)

        self.obs = self.first_observation(seed + 1000 * self.actor_id)
        self.episode, self.step, self.actor_steps = 0, 0, 0
        self.processed = 0              # this actor's transitions the learner has processed
        self.awaiting_action = False
        self.blocked_since = None
        self.last_sent = 0.0
        self.last_transition = None
        self._reset_episode_stats()
        self.get_logger().info(f'sim {self.actor_id}: {self.task}, lockstep '
                               f'{"max_lag=%d" % self.max_lag if self.lockstep else "off"}')
        # The first step waits until a learner subscribes to the transitions, so a fresh
        # start loses none of them (on_timer checks).
        self.started, self.created = False, time.monotonic()
        self.acknowledged = None     # what the learner last said it has of this actor
        self.start_when_heard()

    def start_when_heard(self):
        if self.started or self.transition_pub.get_subscription_count() < self.subscribers \
                or self.obs_pub.get_subscription_count() < self.subscribers \
                or self.count_subscribers(self.action_topic) < self.subscribers:
            return
        if self.acknowledged is None and time.monotonic() - self.created < 2 * self.resend_period:
            return          # a learner that already has this actor's steps says so at once
        if self.acknowledged:
            # A restarted sim continues its actor's counter, so its steps are new to the
            # learner (not duplicates of what the dead process sent).
            self.actor_steps = self.processed = self.acknowledged
        self.started = True
        self.offer_observation()

    def start_next_episode(self):
        """Count the episode as ended and ask the world for the next one."""
        self.episode += 1
        self.step = 0
        self._reset_episode_stats()
        self.obs = None
        self.next_episode()

    def _reset_episode_stats(self):
        self.ep_return, self.ep_len, self.ep_success = 0.0, 0, False
        self.ext_steps, self.int_acted = 0, False

    def _stamp(self, msg):
        msg.stamp = self.get_clock().now().to_msg()
        return msg

    def _observation_msg(self):
        msg = Observation(actor_id=self.actor_id, episode=self.episode, step=self.step)
        msg.observation = to_f32(self.obs)
        return self._stamp(msg)

    def offer_observation(self):
        """Publish the pending observation, unless lockstep says the learner is too far behind
        (or the world has not reported it yet)."""
        if self.obs is None:
            return
        if self.lockstep and self.actor_steps - self.processed > self.max_lag:
            if self.blocked_since is None:
                self.blocked_since = time.monotonic()
            return
        self.blocked_since = None
        self.obs_pub.publish(self._observation_msg())
        self.awaiting_action = True
        self.last_sent = time.monotonic()

    def on_action(self, msg):
        if msg.actor_id != self.actor_id:
            return self.reject('action', f'for actor {msg.actor_id}, this is {self.actor_id}')
        try:
            action = check_action(msg, self.act_dim, self.max_action)
        except Rejected as e:
            return self.reject('action', str(e))
        if not self.awaiting_action or (msg.episode, msg.step) != (self.episode, self.step):
            self.repeats += 1  # an answer to a re-sent observation already acted on
            return
        self.awaiting_action = False
        self.apply(msg, action)

    # --- the world: this env (the robot adapter overrides these) ------------------------------
    def make_world(self, horizon):
        self.env = make_task(self.task, horizon)

    def first_observation(self, seed):
        return self.env.reset(seed=seed)[0]

    def apply(self, msg, action):
        """Step the world with the action of `msg`, then complete() the step (here at once)."""
        self.complete(msg, action, *self.env.step(action))

    def next_episode(self):
        """Reset the world, set self.obs and offer it (here at once)."""
        self.obs, _ = self.env.reset()
        self.offer_observation()

    def complete(self, msg, action, next_obs, reward, terminated, truncated, info):
        """The step is done in the world: publish its transition (and the episode's summary),
        then offer the next observation."""
        self.actor_steps += 1
        t = Transition(actor_id=self.actor_id, episode=self.episode, step=self.step,
                       actor_steps=self.actor_steps, reward=float(reward),
                       terminated=bool(terminated), truncated=bool(truncated),
                       phase=msg.phase, policy_version=msg.policy_version)
        t.observation = to_f32(self.obs)
        t.action = to_f32(action)
        t.next_observation = to_f32(next_obs)
        t.sample = msg.sample       # on-policy learners need the sample behind the action
        self.last_transition = self._stamp(t)
        self.transition_pub.publish(t)

        self.ep_return += float(reward)
        self.ep_len += 1
        self.ep_success = self.ep_success or bool(info.get('success', False))
        if msg.phase == Action.PHASE_EXT and not self.int_acted:
            self.ext_steps += 1
        self.int_acted = self.int_acted or msg.phase == Action.PHASE_INT
        if terminated or truncated:
            self.episode_pub.publish(self._stamp(EpisodeSummary(
                actor_id=self.actor_id, episode=self.episode, actor_steps=self.actor_steps,
                episode_return=self.ep_return, length=self.ep_len,
                success=self.ep_success and self.has_success, ext_steps=self.ext_steps,
                switched=self.int_acted, truncation_p=msg.truncation_p)))
            return self.start_next_episode()
        self.obs = next_obs
        self.step += 1
        self.offer_observation()

    def on_status(self, msg):
        self.acknowledged = self.acknowledged or 0
        for actor_id, steps in zip(msg.actor_ids, msg.actor_processed_steps):
            if actor_id == self.actor_id:
                self.processed = int(steps)
                if not self.started:
                    self.acknowledged = int(steps)
        if self.blocked_since is not None:
            self.offer_observation()

    def on_timer(self):
        if not self.started:
            return self.start_when_heard()
        now = time.monotonic()
        if self.awaiting_action and now - self.last_sent > self.resend_period:
            self.obs_pub.publish(self._observation_msg())      # the policy may have missed it
            self.last_sent = now
        if self.blocked_since is not None and self.last_transition is not None \
                and now - self.blocked_since > self.resend_period:
            # The learner may have restarted. Stamped anew: receivers drop a repeated stamp
            # as a replay.
            self.transition_pub.publish(self._stamp(self.last_transition))
            self.blocked_since = now

    def close(self):
        self.env.close()


def main(args=None):
    torch.set_num_threads(1)
    return run_node(SimNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
