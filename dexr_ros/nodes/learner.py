"""learner node: replay buffer, the core's updates, versioned weights, evaluation, run directory.

Each accepted Transition goes into the shared buffer and, past the warm-up, is followed by one
learner update (two TD3 updates and an intrinsic-model update for dexr), so the
update-to-data ratio is the paper's 1 however many actors feed it. Actor weights go out every
`weights_every` updates on a transient-local topic; a LearnerStatus after every transition
tells each sim how far the learner has got (lockstep). `beta` can be changed at runtime.
"""
import time
import uuid
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
from dexr_msgs.msg import EpisodeSummary, EvaluationResult, LearnerStatus, PolicyWeights, \
    Transition
from rclpy.node import Node

from ..core.algorithms import make_learner
from ..core.config import (OFF_POLICY, ON_POLICY, PRECISIONS, TD3Config, is_maze, replace,
                           to_dict, validated_beta)
from ..core.evaluation import eval_seed, evaluate
from ..core.options import config_from_params, node_options
from ..core.replay import ReplayBuffer, replay_capacity
from ..core.serialization import pack
from ..core.tasks import EXTERNAL_REWARD_BOUND, make_task, task_info, value_bounds
from ..records.bags import transitions
from ..records.host import cpu_description, precision_warning, resolve_precision
from ..records.runio import RunDirectory
from ..records.runtime import RuntimeLog
from . import qos
from ..security.auth import bag_tag_check
from .signing import SignedPublisher, checked, node_signer
from .diagnostics import Diagnostics
from .learner_checkpoints import LearnerCheckpoints
from .messages import Rejected, RejectCounter, check_transition, weights_fields
from .params import (accept, bool_param, coerce_yaml_numbers, declare_options, float_param,
                     int_param, refuse, str_param, tell_values)
from .spin import run_node


class LearnerNode(LearnerCheckpoints, Node):
    """The TD3 family's learner; nodes/onpolicy_learner.py overrides the hooks for EIPO."""
    ALGORITHMS = OFF_POLICY
    DEFAULT_HIDDEN = TD3Config().hidden

    def __init__(self, **kwargs):
        super().__init__('learner', **kwargs)
        coerce_yaml_numbers(self)
        # Every RunConfig field the graph has, one parameter each (core/options.py).
        values = declare_options(self, node_options('learner'),
                                 defaults={'hidden': self.DEFAULT_HIDDEN,
                                           'algorithm': self.ALGORITHMS[0]},
                                 choices={'algorithm': self.ALGORITHMS})
        task_info(values['task'])        # an unknown task is refused with the known ones
        # The policy's options too, so that config.yaml records the whole run.
        values.update(declare_options(self, node_options('policy'), record_only=True))
        task, algorithm, beta = values['task'], values['algorithm'], values['beta']
        intrinsic, hidden, seed = values['intrinsic'], values['hidden'], values['seed']
        impl, threads = values['impl'], values['threads']
        precision = str_param(self, 'precision', 'auto', 'matmul precision (bf16: bf16 copies '
                              'of fp32 masters; auto, the default: bf16 where the host has '
                              'AMX, fp32 elsewhere and for eipo)', (*PRECISIONS, 'auto'))
        if precision == 'auto':          # the learner node trains on the CPU
            precision = resolve_precision('auto', 'cpu', self.ALGORITHMS != OFF_POLICY, impl)
            self.get_logger().info(f'precision auto: {precision} ({cpu_description()})')
        slow = precision_warning(precision)
        if slow:
            self.get_logger().warning(slow)
        self.weights_every = int_param(self, 'weights_every', 10, 'publish actor weights every '
                                       'N updates', 1)
        run_dir = str_param(self, 'run_dir', 'runs/ros', 'run directory')
        actors = int_param(self, 'actors', 1, 'actor pairs of this run: transitions from other '
                           'actor ids are refused', 1, 4096)
        self.actor_ids = range(actors)
        extra = self.declare_extra_params()
        resume = bool_param(self, 'resume', False, 'continue from run_dir/checkpoint.pt and '
                            'replay.npz if they exist (the bringup sets it on a restart)')
        self.checkpoint_every = int_param(self, 'checkpoint_every', 0, 'checkpoint (weights, '
                                          'optimizers, replay, counters) every N transitions '
                                          '(0: only at evaluations and the end)', 0)
        self.max_step_jump = int_param(
            self, 'max_step_jump', 100, "largest gap in an actor's step counter taken as lost "
            'data; a bigger jump is refused (lockstep keeps real gaps within max_lag + 1)', 1)
        max_abs_reward = float_param(
            self, 'max_abs_reward', 0.0, 'largest |reward| a transition may carry; bigger is '
            'refused (0, the default: the task\'s own bound, 1 for sparse tasks, 1000 for dense '
            f'locomotion, a gym: env\'s finite reward_range, else {EXTERNAL_REWARD_BOUND:g})',
            0.0, 1e300, read_only=True)
        self.actor_silence_s = float_param(
            self, 'actor_silence_s', 10.0, 'seconds without a transition from an actor before '
            'the learner says so (diagnostics "silent actors", one log line; it waits, '
            'training only on new steps)', 0.5, 86400.0, read_only=True)
        self.add_on_set_parameters_callback(self.validate_params)
        self.add_post_set_parameters_callback(self.apply_params)

        cfg = config_from_params(values)
        self.cfg = replace(cfg, agent=self.agent_config(cfg.agent, tuple(hidden), actors,
                                                        extra)).validate()
        if threads > 0:
            torch.set_num_threads(threads)
        torch.manual_seed(seed)
        self.info = task_info(task)
        self.eval_env = make_task(task)
        obs_dim = self.eval_env.observation_space.shape[0]
        act_dim = self.eval_env.action_space.shape[0]
        self.obs_dim, self.act_dim = obs_dim, act_dim
        # What no step of the task can give (from the evaluation env: no second env built).
        self.bounds = value_bounds(task, max_abs_reward, self.eval_env)
        self.reject = RejectCounter(self.get_logger())
        self.signer = node_signer(self, 'learner')      # before build_core: a bag's tags
        self.build_core(precision)
        ckpt = None
        if resume and (Path(run_dir) / 'checkpoint.pt').is_file():
            # Before any run file is touched: a checkpoint of another shape is refused here.
            ckpt = self.resumable_checkpoint(Path(run_dir))
        self.run = RunDirectory(Path(run_dir), {**to_dict(self.cfg),
                                                'weights_every': self.weights_every,
                                                'precision': precision},
                                resume=resume)
        self.run_id = uuid.uuid4().hex[:12]
        # beta set at runtime, kept at once with its env step (records/runtime.py).
        self.runtime = RuntimeLog(run_dir, self.get_fully_qualified_name())
        self.telling_values = False     # (a fresh run's RunDirectory cleared the log)

        self.processed = {}           # actor_id -> last actor_steps processed
        self.received = 0             # accepted transitions, all actors
        self.duplicates = 0
        self.lost = 0
        self.version = 0
        self.done = False
        self.window = defaultdict(list)
        self.last_metrics = {}
        # Transitions since the last log line, and how many of them int acted (DEXR: is the
        # switch active?).
        self.window_steps, self.window_int = 0, 0
        self.int_share = float('nan')
        self.rate_mark = (time.monotonic(), 0)
        self.updates_per_second = 0.0
        self.unchecked_gap = set()    # actors whose first step after a resume may jump
        self.episodes = 0
        if ckpt is not None:
            self.restore(Path(run_dir), ckpt)
        if resume:
            self.restore_runtime_values()

        self.weights_pub = SignedPublisher(
            self.create_publisher(PolicyWeights, 'policy_weights', qos.WEIGHTS), self.signer)
        self.status_pub = SignedPublisher(
            self.create_publisher(LearnerStatus, 'learner_status', qos.STATUS), self.signer)
        self.eval_pub = SignedPublisher(
            self.create_publisher(EvaluationResult, 'evaluation', qos.EVENTS), self.signer)
        self.create_subscription(Transition, 'transition', checked(
            self.signer, self.reject, 'transition', self.on_transition), qos.TRANSITION)
        self.create_subscription(EpisodeSummary, 'episode', checked(
            self.signer, self.reject, 'episode', self.on_episode), qos.EVENTS)
        self.create_timer(1.0, self.publish_status)   # keeps idle actors informed
        # A silent actor (a partition, a dead host): said once, and when it is back. The
        # learner waits meanwhile: it trains one update per new step, none without them.
        self.heard = {}               # actor -> monotonic time of its last accepted step
        self.silent = {}              # actor -> its last step's time, while it is silent
        self.create_timer(1.0, self.check_silence)
        self.diagnostics = Diagnostics(self, self.diagnostic_values, self.reject)
        self.publish_weights()
        self.publish_status()
        self.get_logger().info(f'learner {self.run_id}: {algorithm}'
                               f'{"+" + intrinsic if self.learner.intrinsic else ""} on {task}, '
                               f'beta={beta:g}, run directory {run_dir}')

    # --- hooks (the on-policy learner overrides these) -------------------------------------
    def declare_extra_params(self):
        return {}

    def agent_config(self, agent, hidden, actors, extra):
        return agent

    def build_core(self, precision):
        self.learner = make_learner(self.obs_dim, self.act_dim,
                                    self.eval_env.action_space.high.astype(np.float32),
                                    self.cfg.agent, precision)
        replay_from = str_param(self, 'replay_from', '', 'a rosbag2 bag (bringup --record) '
                                'whose transitions fill the replay buffer first (offline data '
                                'as a warm start, checked row by row)')
        replay_keys = str_param(self, 'replay_key_dir', '', 'the key directory of the run '
                                'that recorded replay_from: rows its actors did not tag are '
                                "refused; empty: this run's key_dir")
        rows = []
        if replay_from:
            rows, refused = transitions(replay_from, self.obs_dim, self.act_dim,
                                        self.bag_tag_check(replay_from, replay_keys),
                                        self.bounds)
            self.get_logger().info(f'{replay_from}: {len(rows)} transitions into the replay '
                                   'buffer' + (f'; refused {refused}' if refused else ''))
        capacity = replay_capacity(self.cfg.steps + len(rows) if self.cfg.steps else 0)
        self.buffer = ReplayBuffer(self.obs_dim, self.act_dim, capacity=max(1, capacity),
                                   seed=self.cfg.seed)
        for obs, act, reward, nxt, term, phase in rows:
            self.buffer.add(obs, act, reward, nxt, term, phase)

    def bag_tag_check(self, bag, key_dir):
        """A bag's rows checked as the topic's are: each Transition's tag against its actor's
        key, derived from the recording run's actors.key (replay_key_dir's, else this run's).
        A run without keys checks them for form only, and says so."""
        if not key_dir and not self.signer.enabled:
            self.get_logger().warning(f'{bag}: its rows are checked for form only, not for '
                                      'their actors\' tags (no key_dir, no replay_key_dir)')
            return None
        try:
            return bag_tag_check(key_dir, self.reject.kind_of,
                                 None if key_dir else self.signer)
        except ValueError as e:
            raise ValueError(f'replay_key_dir: {e}') from None

    def check_silence(self):
        """Once a second: an actor silent for longer than actor_silence_s, said once."""
        if self.done:
            return
        now = time.monotonic()
        for actor, last in self.heard.items():
            if actor not in self.silent and now - last > self.actor_silence_s:
                self.silent[actor] = last
                self.get_logger().warning(
                    f'no transition from actor {actor} for {now - last:.0f} s (a partition or '
                    'a dead actor host?); waiting for it: no step, no update')

    def diagnostic_values(self):
        now = time.monotonic()
        return {'silent actors': ' '.join(f'{a}:{now - self.silent[a]:.0f}s'
                                          for a in sorted(self.silent)) or 'none',
                'run id': self.run_id, 'received': self.received, 'lost': self.lost,
                'duplicates': self.duplicates, 'updates': self.learner.updates,
                'updates/s': self.updates_per_second, 'weights version': self.version,
                'beta': self.learner.beta, 'done': self.done,
                'int share (last window)': self.int_share,
                'actors': ' '.join(f'{a}:{s}' for a, s in self.processed.items())}

    def evaluated_agent(self):
        return self.learner.agents[self.learner.spec.evaluated]

    def weights_modules(self):
        return self.learner.actors()

    # --- parameters ---------------------------------------------------------------------
    def validate_params(self, params):
        for p in params:
            if p.name == 'beta':
                try:
                    validated_beta(p.value)
                except (TypeError, ValueError) as e:
                    return refuse(str(e))
        return accept()

    def apply_params(self, params):
        for p in params:
            if p.name == 'beta':
                self.learner.set_beta(p.value)
                if self.telling_values:
                    continue
                self.runtime.record({'beta': self.learner.beta}, self.received)
                self.get_logger().info(f'beta now {self.learner.beta:g} '
                                       f'(from update {self.learner.updates})')

    def restore_runtime_values(self):
        """A restarted learner trains with the beta in force when it stopped: the last one
        set at runtime (kept at once), else its checkpoint's; its parameter then says so."""
        beta = self.runtime.latest().get('beta', self.learner.beta)
        refused = tell_values(self, {'beta': float(beta)})
        if refused:
            self.get_logger().warning(f'runtime values not restored: {"; ".join(refused)}')
        elif beta != self.cfg.agent.beta:
            self.get_logger().info(f'beta {beta:g}, as set at runtime before the restart')

    # --- data in --------------------------------------------------------------------------
    def on_transition(self, msg):
        parsed = self.admit(msg)
        if parsed is not None:
            self.consume(msg, *parsed)
            self.publish_status()

    def admit(self, msg):
        """The transition's (obs, action, reward, next_obs) if it is new, valid and in budget,
        else None (duplicates, refusals and gaps counted here)."""
        actor = int(msg.actor_id)
        if actor not in self.actor_ids:
            return self.reject('transition', f'actor id {actor} is not one of this run\'s '
                               f'{len(self.actor_ids)} actor(s)')
        last = self.processed.get(actor)
        if last is not None and msg.actor_steps <= last:
            self.duplicates += 1            # a re-send after a slow answer: already have it
            return self.publish_status()
        try:
            parsed = check_transition(msg, self.obs_dim, self.act_dim, self.bounds)
        except Rejected as e:
            return self.reject('transition', str(e))
        if self.done:
            return  # budget spent: unacknowledged, so lockstep holds the actors where they are
        # An actor this learner has not heard from may be anywhere in its count (this learner
        # restarted before its first checkpoint): its first step sets the baseline.
        if last is not None and msg.actor_steps - last - 1 > self.max_step_jump \
                and actor not in self.unchecked_gap:
            # Not progress: a forged or broken counter would otherwise release lockstep and
            # count as lost the steps it skipped.
            return self.reject('transition', f'actor {actor} jumped from step {last or 0} to '
                               f'{msg.actor_steps} (more than max_step_jump='
                               f'{self.max_step_jump})')
        # A gap in an actor's step counter is data that never arrived (e.g. the first steps of a
        # sim that started before this learner subscribed): count it, do not wait for it.
        self.lost += int(msg.actor_steps - (last or 0) - 1)
        self.unchecked_gap.discard(actor)
        self.processed[actor] = int(msg.actor_steps)
        now = time.monotonic()
        if actor in self.silent:
            self.get_logger().info(f'actor {actor} is back after {now - self.silent.pop(actor):.0f}'
                                   ' s without a transition')
        self.heard[actor] = now
        return parsed

    def consume(self, msg, obs, action, reward, next_obs):
        self.buffer.add(obs, action, reward, next_obs, msg.terminated, msg.phase)
        self.received += 1
        self.window_steps += 1
        self.window_int += msg.phase == Transition.PHASE_INT
        if self.received > self.cfg.start_steps:
            self.train_step()
        if self.cfg.eval_every and self.received % self.cfg.eval_every == 0:
            self.evaluate_and_checkpoint()
        elif self.checkpoint_every and self.received % self.checkpoint_every == 0:
            self.save_checkpoint()
        if self.cfg.steps and self.received >= self.cfg.steps:
            self.finish()

    def on_episode(self, msg):
        if not 0.0 <= msg.truncation_p <= 1.0:
            return self.reject('episode', f'truncation_p {msg.truncation_p} is not a '
                               'probability')
        self.episodes += 1             # all actors, across restarts and resumes
        self.run.log('episodes', {
            'env_steps': self.received, 'episodes_total': self.episodes,
            'actor_id': msg.actor_id, 'episode': msg.episode,
            'actor_steps': msg.actor_steps, 'return': msg.episode_return, 'length': msg.length,
            'success': int(msg.success) if self.info.has_success else float('nan'),
            'ext_steps': msg.ext_steps, 'switched': int(msg.switched),
            'truncation_p': msg.truncation_p}, self.received)

    # --- learning -------------------------------------------------------------------------
    def train_step(self):
        metrics = self.learner.update(self.buffer.sample(self.cfg.agent.td3.batch_size))
        for k, v in metrics.items():
            self.window[k].append(v)
        updates = self.learner.updates
        if updates % self.weights_every == 0:
            self.publish_weights()
        if updates % self.cfg.log_every == 0:
            now = time.monotonic()
            t0, u0 = self.rate_mark
            self.updates_per_second = (updates - u0) / max(1e-9, now - t0)
            self.rate_mark = (now, updates)
            self.last_metrics = {k: float(torch.stack(v).mean()) for k, v in self.window.items()}
            self.window.clear()
            self.int_share = self.window_int / max(1, self.window_steps)
            self.window_steps, self.window_int = 0, 0
            self.run.log('train', {'env_steps': self.received, 'updates': updates,
                                   'updates_per_second': self.updates_per_second,
                                   'beta': self.learner.beta, 'int_share': self.int_share,
                                   **self.last_metrics}, updates)

    def evaluate_and_checkpoint(self, at=None):
        """at: the env steps the row is filed under (default: the transitions received; the
        on-policy learner evaluates at the rollout boundary after each multiple of eval_every,
        files the row under the multiple and keeps the actual count beside it)."""
        if self.cfg.eval_episodes:
            gamma = (self.cfg.agent.eipo if self.cfg.agent.algorithm in ON_POLICY
                     else self.cfg.agent.td3).gamma
            res = evaluate(self.eval_env, self.evaluated_agent(), self.cfg.eval_episodes,
                           gamma, seed=eval_seed(self.cfg.seed))
            if not self.info.has_success:
                res['success_rate'] = float('nan')
            at = self.received if at is None else at
            extra = {} if at == self.received else {'actual_env_steps': self.received}
            self.run.log('evaluations', {'env_steps': at, 'updates': self.learner.updates,
                                         **res, **extra}, at)
            msg = EvaluationResult(env_steps=at, policy_version=self.version,
                                   episodes=res['episodes'], mean_return=res['mean_return'],
                                   std_return=res['std_return'],
                                   success_rate=res['success_rate'],
                                   mean_length=res['mean_length'])
            msg.stamp = self.get_clock().now().to_msg()
            self.eval_pub.publish(msg)
        self.save_checkpoint()

    def finish(self):
        """The budget is spent: final evaluation and checkpoint, then no more updates."""
        if self.cfg.eval_every == 0 or self.received % self.cfg.eval_every != 0:
            self.evaluate_and_checkpoint()
        if self.buffer is not None and is_maze(self.cfg.task):
            n = len(self.buffer)     # coverage of the graph's data, as the runner keeps it
            self.run.save_visits(self.buffer.obs[:n], self.buffer.phase[:n])
        self.publish_weights()
        self.done = True
        self.get_logger().info(f'budget of {self.cfg.steps} steps reached after '
                               f'{self.learner.updates} updates')

    # --- data out -------------------------------------------------------------------------
    def publish_weights(self):
        self.version += 1
        packet = pack(self.weights_modules(), self.version)
        msg = weights_fields(packet, PolicyWeights(learner_updates=self.learner.updates,
                                                   run_id=self.run_id))
        msg.stamp = self.get_clock().now().to_msg()
        self.weights_pub.publish(msg)

    def publish_status(self):
        m = self.last_metrics
        msg = LearnerStatus(run_id=self.run_id, done=self.done,
                            transitions_received=self.received,
                            transitions_rejected=self.reject.total,
                            updates=self.learner.updates, trained_steps=self.received,
                            weights_version=self.version, beta=self.learner.beta,
                            ext_critic_loss=m.get('ext/critic_loss', float('nan')),
                            int_critic_loss=m.get('int/critic_loss', float('nan')),
                            intrinsic_loss=m.get('intrinsic_loss', float('nan')),
                            intrinsic_reward_mean=m.get('intrinsic_reward', float('nan')),
                            updates_per_second=self.updates_per_second,
                            transitions_lost=self.lost)
        msg.actor_ids = list(self.processed)
        msg.actor_processed_steps = list(self.processed.values())
        msg.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)

    def close(self):
        """Ctrl-C: keep what was learned. On a full disk the WriteFailed goes up (run_node
        says it in one line and exits WRITE_FAILED); the last checkpoint stays."""
        try:
            if not self.done:
                self.save_checkpoint()
        finally:
            self.run.close()


def main(args=None):
    return run_node(LearnerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
