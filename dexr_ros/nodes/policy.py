"""policy node: the ext and int actors; picks who acts each step (DEXR's stochastic switch).

It answers each Observation with an Action carrying the phase and the weights version used,
through the core's ActingPolicy (the same code the in-process runner collects with). New
weights are loaded only after the manifest, shapes, checksum and a newer version are checked;
otherwise the old ones stay. Parameters truncation_p, truncation_p_final and truncation_decay
can be changed at runtime; a change applies from the next step (setting p resets it).
"""
import numpy as np
import torch
from dexr_msgs.msg import Action, Observation, PolicyWeights
from rclpy.node import Node

from ..core.collection import ActingPolicy, make_actors
from ..core.config import ALGORITHMS, TruncationConfig
from ..core.eipo import EipoActor, OnPolicyActing, to_bounds
from ..core.serialization import WeightsError, from_manifest, unpack_into
from ..core.tasks import task_spaces
from ..core.truncation import TruncationSchedule
from . import qos
from .auth import SignedPublisher, checked, node_signer
from .diagnostics import Diagnostics
from .messages import Rejected, RejectCounter, check_observation, to_f32
from .params import (accept, bool_param, coerce_numbers_to_double, float_param, int_list_param,
                     int_param, refuse, str_param, task_param)
from .spin import run_node

SCHEDULE_PARAMS = ('truncation_p', 'truncation_p_final', 'truncation_decay')


class PolicyNode(Node):
    def __init__(self, **kwargs):
        super().__init__('policy', **kwargs)
        coerce_numbers_to_double(self)
        self.task = task_param(self)
        self.algorithm = str_param(self, 'algorithm', 'dexr', 'who acts and learns', ALGORITHMS)
        self.actor_id = int_param(self, 'actor_id', 0, 'id of this actor pair', 0, 2 ** 31)
        on_policy = self.algorithm == 'eipo'
        hidden = int_list_param(self, 'hidden', [64, 64] if on_policy else [256, 256],
                                'actor MLP widths')
        seed = int_param(self, 'seed', 0, 'seed of the switch and the noise', 0)
        if on_policy:
            return self._init_on_policy(hidden, seed)
        start_steps = int_param(self, 'start_steps', 5000, 'uniformly random actions first '
                                '(this actor)', 0)
        expl_noise = float_param(self, 'expl_noise', 0.1, 'Gaussian collection noise x '
                                 'max_action (TD3)', 0.0, 10.0, read_only=True)
        trunc = TruncationConfig(
            float_param(self, 'truncation_p', 0.01, 'DEXR: probability of handing over to int '
                        'before each step; setting it resets p (A.1: 1 - gamma)', 0.0, 1.0),
            float_param(self, 'truncation_p_final', 0.01, 'floor of p (A.1: 1/H)', 0.0, 1.0),
            float_param(self, 'truncation_decay', 1.0, 'p <- max(p_final, p * decay) after '
                        'each episode', 1e-9, 1.0)).validate()
        # Where the decayed schedule and the warm-up count are kept across restarts and
        # --resume (the bringup names a file in the run directory; '' keeps nothing).
        self.state_file = str_param(self, 'state_file', '', 'JSON file of the current p and '
                                    'the actions taken, read at start, written on close')
        self.resume = bool_param(self, 'resume', False, 'continue the schedule from state_file')
        self.add_on_set_parameters_callback(self.validate_params)
        self.add_post_set_parameters_callback(self.apply_params)

        obs_dim, act_dim, max_action = task_spaces(self.task)
        self.obs_dim = obs_dim
        torch.manual_seed(seed)
        self.actors = make_actors(self.algorithm, obs_dim, act_dim, max_action, tuple(hidden))
        self.policy = ActingPolicy(self.algorithm, self.actors, TruncationSchedule(trunc),
                                   max_action, expl_noise, start_steps,
                                   seed=seed + 7919 * self.actor_id)
        self.onpolicy = None
        self._load_state()
        # The current p (decayed since it was last set) is here, not in the parameter.
        self._common_init(lambda: {
            'actor id': self.actor_id, 'weights version': self.version,
            'actions': self.policy.steps, 'truncation p (current)': self.policy.schedule.p,
            'truncation p final': self.policy.schedule.p_final,
            'truncation decay': self.policy.schedule.decay,
            'episode': -1 if self.episode is None else self.episode})
        self.get_logger().info(f'policy {self.actor_id}: {self.algorithm} on {self.task}, '
                               f'p={trunc.truncation_p}')

    def _init_on_policy(self, hidden, seed):
        """EIPO's actor: samples the collecting policy, and holds an observation that would be
        acted on with stale weights until the learner's next version arrives."""
        rollout_steps = int_param(self, 'rollout_steps', 32, 'actions per weights version: '
                                  "this actor's share of the learner's rollout (A.4.2: 32)", 1)
        self.obs_dim, act_dim, self.max_action = task_spaces(self.task)
        torch.manual_seed(seed)
        self.actors = {'eipo': EipoActor(self.obs_dim, act_dim, tuple(hidden))}
        self.onpolicy = OnPolicyActing(self.actors['eipo'], rollout_steps,
                                       seed + 7919 * self.actor_id)
        self.held = None
        self.state_file, self.policy = '', None
        self._common_init(lambda: {
            'actor id': self.actor_id, 'weights version': self.version,
            'actions': self.onpolicy.steps, 'actions with this version': self.onpolicy.acted,
            'holding an observation for new weights': self.held is not None})
        self.get_logger().info(f'policy {self.actor_id}: eipo on {self.task}, '
                               f'{rollout_steps} actions per weights version')

    def _common_init(self, diagnostics):
        self.version, self.run_id = 0, ''
        self.episode = None           # episode currently being acted in
        self.last_key, self.last_action = None, None
        self.reject = RejectCounter(self.get_logger())
        self.signer = node_signer(self)
        self.action_pub = SignedPublisher(
            self.create_publisher(Action, 'action', qos.STEP), self.signer)
        self.create_subscription(Observation, 'observation', checked(
            self.signer, self.reject, 'observation', self.on_observation), qos.STEP)
        self.create_subscription(PolicyWeights, 'policy_weights', checked(
            self.signer, self.reject, 'policy_weights', self.on_weights), qos.WEIGHTS)
        self.diagnostics = Diagnostics(self, diagnostics, self.reject)

    # --- parameters: validate in on-set, change state in post-set --------------------------
    def validate_params(self, params):
        values = {p.name: p.value for p in params if p.name in SCHEDULE_PARAMS}
        if values:
            s = self.policy.schedule
            try:
                TruncationConfig(values.get('truncation_p', s.p),
                                 values.get('truncation_p_final', s.p_final),
                                 values.get('truncation_decay', s.decay)).validate()
            except (ValueError, TypeError) as e:
                return refuse(str(e))
        return accept()

    def apply_params(self, params):
        values = {p.name: p.value for p in params if p.name in SCHEDULE_PARAMS}
        if values:
            self.policy.schedule.set(**values)
            self.get_logger().info('truncation schedule now ' + ', '.join(
                f'{k}={v:g}' for k, v in self.policy.schedule.state_dict().items()))

    # --- the step protocol -------------------------------------------------------------------
    def on_observation(self, msg):
        if msg.actor_id != self.actor_id:
            return self.reject('observation', f'for actor {msg.actor_id}, this is '
                               f'{self.actor_id}')
        key = (msg.episode, msg.step)
        if key == self.last_key:
            # The sim re-sent it (our action may have been lost): answer the same again.
            return self.action_pub.publish(self.last_action)
        try:
            obs = check_observation(msg, self.obs_dim)
        except Rejected as e:
            return self.reject('observation', str(e))
        if self.onpolicy is not None:
            return self._act_on_policy(msg, key, obs)
        if msg.episode != self.episode:
            if self.episode is not None:
                self.policy.end_episode()
                self.save_state()
            self.policy.begin_episode()
            self.episode = msg.episode
        action, phase = self.policy.step(obs)
        out = Action(actor_id=self.actor_id, episode=msg.episode, step=msg.step,
                     phase=int(phase), policy_version=self.version)
        out.stamp = self.get_clock().now().to_msg()
        out.action = to_f32(action)
        self.last_key, self.last_action = key, out
        self.action_pub.publish(out)

    def _act_on_policy(self, msg, key, obs):
        if not self.onpolicy.ready(self.version):
            self.held = msg     # answered as soon as the next weights version arrives
            return
        self.held = None
        sample = self.onpolicy.step(obs)
        acting = self.actors['eipo'].acting
        out = Action(actor_id=self.actor_id, episode=msg.episode, step=msg.step,
                     phase=Action.PHASE_INT if acting == 'mixed' else Action.PHASE_EXT,
                     policy_version=self.version)
        out.stamp = self.get_clock().now().to_msg()
        out.action = to_f32(to_bounds(sample, self.max_action))
        out.sample = to_f32(sample)
        self.last_key, self.last_action = key, out
        self.action_pub.publish(out)

    def on_weights(self, msg):
        if msg.run_id == self.run_id and msg.version <= self.version:
            return self.reject('weights', f'version {msg.version} is not newer than '
                               f'{self.version}')
        try:
            packet = from_manifest(msg.version, msg.names, msg.ranks, msg.dims,
                                   np.frombuffer(msg.data, np.float32), msg.checksum)
            unpack_into(packet, self.actors)
        except WeightsError as e:
            return self.reject('weights', str(e))
        if msg.run_id != self.run_id and self.run_id:
            self.get_logger().warning(f'learner run changed ({self.run_id} -> {msg.run_id})')
        self.version, self.run_id = int(msg.version), msg.run_id
        if self.onpolicy is not None:
            self.onpolicy.new_version()
            if self.held is not None:
                self.on_observation(self.held)
            return
        if msg.learner_updates > 0:
            # Trained weights: a restarted policy must not redo the random warm-up.
            self.policy.steps = max(self.policy.steps, self.policy.start_steps)

    def _load_state(self):
        import json
        import os
        if not self.resume or not self.state_file or not os.path.isfile(self.state_file):
            return
        try:
            with open(self.state_file) as f:
                state = json.load(f)
            self.policy.schedule.set(float(state['truncation_p']),
                                     float(state['truncation_p_final']),
                                     float(state['truncation_decay']))
            self.policy.steps = int(state['actions'])
        except (OSError, ValueError, KeyError, TypeError) as e:
            self.get_logger().warning(f'ignoring {self.state_file}: {e}')
            return
        self.get_logger().info(f'continuing from {self.state_file}: p={self.policy.schedule.p:g}'
                               f' after {self.policy.steps} actions')

    def save_state(self):
        import json
        import os
        if not self.state_file:     # eipo's actor keeps no state ('')
            return
        tmp = self.state_file + '.tmp'
        with open(tmp, 'w') as f:
            json.dump({**self.policy.schedule.state_dict(), 'actions': self.policy.steps}, f)
        os.replace(tmp, self.state_file)

    def close(self):
        self.save_state()


def main(args=None):
    torch.set_num_threads(1)
    return run_node(PolicyNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
