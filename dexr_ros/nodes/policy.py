"""policy node: the ext and int actors; picks who acts each step (DEXR's stochastic switch).

It answers each Observation with an Action carrying the phase and the weights version used,
through the core's ActingPolicy (the same code the in-process runner collects with). New
weights are loaded only after the manifest, shapes, checksum and a newer version are checked;
otherwise the old ones stay. DEXR's p follows the run's env-step count (all actors: the
learner's signed LearnerStatus says it, this actor's own actions since fill the gap), as
core/truncation.py defines; truncation_p, truncation_p_final, truncation_decay_start and
truncation_decay_steps can be changed at runtime, from the next step (setting p resets it).
EIPO's actor is the subclass in onpolicy_policy.py (the bringup starts that module for eipo).
"""
import json
import os

import numpy as np
import torch
from dexr_msgs.msg import Action, LearnerStatus, Observation, PolicyWeights
from rclpy.node import Node

from ..core.collection import ActingPolicy, make_actors
from ..core.config import (ACTOR_REMEDY_AGENTS, ACTOR_TRUNKS, OFF_POLICY, TRUNCATION_FIELDS,
                           ActorLossConfig, RunConfig, TD3Config, TruncationConfig)
from ..core.serialization import WeightsError, from_manifest, unpack_into
from ..core.options import node_options
from ..core.tasks import task_spaces
from ..core.truncation import TruncationSchedule
from ..records.runtime import RuntimeLog
from . import qos
from .signing import SignedPublisher, checked, node_signer
from .diagnostics import Diagnostics
from .messages import Rejected, RejectCounter, check_observation, to_f32
from .params import (accept, bool_param, coerce_yaml_numbers, declare_options, int_list_param,
                     int_param, refuse, str_param, task_param, tell_values)
from .spin import run_node

ACTOR_SEED_STRIDE = 7919     # actor i's streams: seed + 7919 i (a prime: no two actors share)
# A weights version more than this ahead of the learner's last status is not the learner's
# (it publishes a few versions per status at most).
VERSION_SLACK = 1000
# This many well-formed updates of the run in a row refused as "not newer": the version we hold
# was not the learner's (a forgery, or a learner restored from an older checkpoint). Take the
# learner's again rather than stay frozen.
RESYNC_AFTER = 20


class ActorNodeBase(Node):
    """What every actor shares: its task and id, the Observation -> Action protocol (a re-sent
    observation gets the same answer again) and checked, versioned weights."""
    ALGORITHMS = OFF_POLICY
    DEFAULT_HIDDEN = TD3Config().hidden

    def __init__(self, **kwargs):
        super().__init__('policy', **kwargs)
        coerce_yaml_numbers(self)
        self.task = task_param(self)
        self.algorithm = str_param(self, 'algorithm', self.ALGORITHMS[0], 'who acts and learns',
                                   self.ALGORITHMS)
        self.actor_id = int_param(self, 'actor_id', 0, 'id of this actor pair', 0, 2 ** 31)
        self.hidden = tuple(int_list_param(self, 'hidden', self.DEFAULT_HIDDEN,
                                           'actor MLP widths'))
        self.seed = int_param(self, 'seed', 0, 'seed of the switch and the noise', 0)
        # The learner's actor shape (issue 46's LayerNorm trunk): the bringup copies it here.
        self.remedies = ActorLossConfig(
            trunk=str_param(self, 'actor_trunk', 'plain', "the learner's actor_trunk",
                            ACTOR_TRUNKS),
            agents=str_param(self, 'actor_remedy_on', 'all', "the learner's actor_remedy_on",
                             ACTOR_REMEDY_AGENTS))
        self.obs_dim, self.act_dim, self.max_action = task_spaces(self.task)
        self.version, self.run_id = 0, ''
        self.episode = None           # episode currently being acted in
        self.last_key, self.last_action = None, None
        self.reject = RejectCounter(self.get_logger())
        self.signer = node_signer(self, 'actor', [self.actor_id])
        self.status_version = None    # the weights version the learner's last status named
        self.stale_in_a_row, self.resyncs = 0, 0
        self.subscribers = int_param(self, 'subscribers', 1, 'answer the first observation '
                                     'once this many subscribe to the actions (2 with a '
                                     'recorder: the bag misses no action)', 1, 64)
        self.heard = False

    def start_topics(self, diagnostics):
        self.action_pub = SignedPublisher(
            self.create_publisher(Action, 'action', qos.STEP), self.signer)
        self.create_subscription(Observation, 'observation', checked(
            self.signer, self.reject, 'observation', self.on_observation), qos.STEP)
        self.create_subscription(PolicyWeights, 'policy_weights', checked(
            self.signer, self.reject, 'policy_weights', self.on_weights), qos.WEIGHTS)
        self.diagnostics = Diagnostics(self, diagnostics, self.reject)

    def on_observation(self, msg):
        if msg.actor_id != self.actor_id:
            return self.reject('observation', f'for actor {msg.actor_id}, this is '
                               f'{self.actor_id}')
        if not self.heard:
            # The sim sees the recorder's subscription in its own graph, which says nothing of
            # whether this node's publisher has matched it yet (DDS discovery is per pair of
            # processes). Unanswered, the sim sends the observation again in resend_period.
            if self.action_pub.get_subscription_count() < self.subscribers:
                return
            self.heard = True
        key = (msg.episode, msg.step)
        if key == self.last_key:
            # The sim re-sent it (our action may have been lost): answer the same again, stamped
            # anew (receivers drop a repeated stamp as a replay).
            self.last_action.stamp = self.get_clock().now().to_msg()
            return self.action_pub.publish(self.last_action)
        try:
            obs = check_observation(msg, self.obs_dim)
        except Rejected as e:
            return self.reject('observation', str(e))
        self.act(msg, key, obs)

    def answer(self, msg, key, action, phase, **fields):
        out = Action(actor_id=self.actor_id, episode=msg.episode, step=msg.step,
                     phase=int(phase), policy_version=self.version, **fields)
        out.stamp = self.get_clock().now().to_msg()
        out.action = to_f32(action)
        self.last_key, self.last_action = key, out
        return out

    def on_weights(self, msg):
        if self.status_version is not None and msg.version > self.status_version + VERSION_SLACK:
            return self.reject('weights', f'version {msg.version} runs ahead of the learner\'s '
                               f'status (version {self.status_version})')
        try:
            packet = from_manifest(msg.version, msg.names, msg.ranks, msg.dims,
                                   np.frombuffer(msg.data, np.float32), msg.checksum)
        except WeightsError as e:
            return self.reject('weights', str(e))
        if msg.run_id == self.run_id and msg.version <= self.version:
            self.stale_in_a_row += 1
            if self.stale_in_a_row < RESYNC_AFTER:
                return self.reject('weights', f'version {msg.version} is not newer than '
                                   f'{self.version}')
            self.resyncs += 1
            self.get_logger().warning(
                f'{self.stale_in_a_row} updates of run {msg.run_id} in a row were older than '
                f'version {self.version}: that was not the learner\'s; back to its version '
                f'{msg.version}')
        try:
            unpack_into(packet, self.actors)
        except WeightsError as e:
            return self.reject('weights', str(e))
        self.stale_in_a_row = 0
        if msg.run_id != self.run_id and self.run_id:
            self.get_logger().warning(f'learner run changed ({self.run_id} -> {msg.run_id})')
        self.version, self.run_id = int(msg.version), msg.run_id
        self.weights_loaded(msg)

    def act(self, msg, key, obs):
        raise NotImplementedError

    def weights_loaded(self, msg):
        pass

    def close(self):
        pass


class PolicyNode(ActorNodeBase):
    """The TD3 family's actor: ext and int (as the algorithm has them), the warm-up, the
    collection noise and DEXR's switch."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = RunConfig()
        start_steps = int_param(self, 'start_steps', defaults.start_steps, 'uniformly random '
                                'actions first (this actor)', 0)
        # Its run options (the collection noise, DEXR's schedule), core/options.py.
        values = declare_options(self, node_options('policy'))
        expl_noise = values.pop('expl_noise')
        trunc = TruncationConfig(**values).validate()
        # Where the schedule and the warm-up count are kept across restarts and --resume
        # (the bringup names a file in the run directory; '' keeps nothing).
        self.state_file = str_param(self, 'state_file', '', 'JSON file of the schedule and '
                                    'the actions taken, read at start, written on close')
        self.resume = bool_param(self, 'resume', False, 'continue the schedule from state_file')
        # Runtime changes of the schedule, recorded with their env step beside the state file.
        self.runtime = RuntimeLog(os.path.dirname(self.state_file) or '.',
                                  self.get_fully_qualified_name()) if self.state_file else None
        self.telling_values = False
        if self.runtime is not None and not self.resume:
            self.runtime.clear()        # a fresh run (an actors-only host too)
        self.add_on_set_parameters_callback(self.validate_params)
        self.add_post_set_parameters_callback(self.apply_params)

        torch.manual_seed(self.seed)
        self.actors = make_actors(self.algorithm, self.obs_dim, self.act_dim, self.max_action,
                                  self.hidden, self.remedies)
        self.policy = ActingPolicy(self.algorithm, self.actors, TruncationSchedule(trunc),
                                   self.max_action, expl_noise, start_steps,
                                   seed=self.seed + ACTOR_SEED_STRIDE * self.actor_id)
        self._load_state()
        if self.resume:
            # The schedule as it was (its state is kept at every change): the parameters too.
            cfg = self.policy.schedule.cfg
            refused = tell_values(self, {f: getattr(cfg, f) for f in TRUNCATION_FIELDS})
            if refused:
                self.get_logger().warning(f'schedule parameters not restored: {refused}')
        # The current p (decayed since it was last set) is here, not in the parameter.
        self.start_topics(lambda: {
            'actor id': self.actor_id, 'weights version': self.version,
            'actions': self.policy.steps, 'truncation p (current)': self.policy.schedule.p,
            'truncation p final': self.policy.schedule.p_final,
            'truncation floor at run step': self.policy.schedule.end,
            'run env steps': self.policy.schedule.step,
            'weights re-synced': self.resyncs,
            'episode': -1 if self.episode is None else self.episode})
        # The run's step count (all actors) that DEXR's p follows.
        self.status_mark = None     # (run steps the learner reported, our actions then)
        self.create_subscription(LearnerStatus, 'learner_status', checked(
            self.signer, self.reject, 'learner_status', self.on_status), qos.STATUS)
        self.get_logger().info(f'policy {self.actor_id}: {self.algorithm} on {self.task}, '
                               f'p={trunc.truncation_p}')

    # --- parameters: validate in on-set, change state in post-set --------------------------
    def validate_params(self, params):
        values = {p.name: p.value for p in params if p.name in TRUNCATION_FIELDS}
        if values:
            current = self.policy.schedule.cfg
            try:
                TruncationConfig(**{f: values.get(f, getattr(current, f))
                                    for f in TRUNCATION_FIELDS}).validate()
            except (ValueError, TypeError) as e:
                return refuse(str(e))
        return accept()

    def apply_params(self, params):
        values = {p.name: p.value for p in params if p.name in TRUNCATION_FIELDS}
        if values and not self.telling_values:
            self.policy.schedule.set(**values)
            # Kept at once: a policy killed right after the change restarts with it.
            self.save_state()
            if self.runtime is not None:
                self.runtime.record(values, self.run_steps())
            s = self.policy.schedule
            self.get_logger().info(
                f'truncation schedule now p={s.p:g} at run step {s.step}, floor '
                f'{s.p_final:g} at run step {s.end}')

    # --- the step protocol -------------------------------------------------------------------
    def act(self, msg, key, obs):
        if msg.episode != self.episode:
            if self.episode is not None:
                self.save_state()
            self.policy.begin_episode()
            self.episode = msg.episode
        self.policy.schedule.advance(self.run_steps())
        p = self.policy.schedule.p
        action, phase = self.policy.step(obs)
        self.action_pub.publish(self.answer(msg, key, action, phase, truncation_p=p))

    def run_steps(self):
        """The run's env steps so far, all actors: the learner's last count plus this actor's
        actions since (others' since then are missed: a few dozen steps at most, as the status
        comes several times a second and lockstep bounds how far actors run ahead)."""
        if self.status_mark is None:
            return self.policy.steps
        reported, ours_then = self.status_mark
        return reported + self.policy.steps - ours_then

    def on_status(self, msg):
        if msg.run_id and self.run_id and msg.run_id != self.run_id:
            return self.reject('learner_status', f'of run {msg.run_id}, acting for '
                               f'{self.run_id}')
        self.status_mark = (int(msg.transitions_received), self.policy.steps)
        self.status_version = int(msg.weights_version)

    def weights_loaded(self, msg):
        if msg.learner_updates > 0:
            # Trained weights: a restarted policy must not redo the random warm-up. (Actions
            # skipped so are not env steps: the run's count from the status stays as it was.)
            jump = max(0, self.policy.start_steps - self.policy.steps)
            self.policy.steps += jump
            if self.status_mark is not None:
                self.status_mark = (self.status_mark[0], self.status_mark[1] + jump)

    def _load_state(self):
        if not self.resume or not self.state_file or not os.path.isfile(self.state_file):
            return
        try:
            with open(self.state_file) as f:
                state = json.load(f)
            self.policy.schedule.load_state_dict(state['schedule'])
            self.policy.steps = int(state['actions'])
        except (OSError, ValueError, KeyError, TypeError) as e:
            self.get_logger().warning(f'ignoring {self.state_file}: {e}')
            return
        s = self.policy.schedule
        self.get_logger().info(f'continuing from {self.state_file}: p={s.p:g} at run step '
                               f'{s.step}, after {self.policy.steps} actions')

    def save_state(self):
        if not self.state_file:
            return
        from ..records.runio import write_atomically    # (a full disk: WriteFailed)
        text = json.dumps({'schedule': self.policy.schedule.state_dict(),
                           'actions': self.policy.steps})
        write_atomically(self.state_file, lambda tmp: tmp.write_text(text))

    def close(self):
        self.save_state()


def main(args=None):
    torch.set_num_threads(1)
    return run_node(PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
