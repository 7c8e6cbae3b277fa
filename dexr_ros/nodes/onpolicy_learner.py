"""on-policy learner node: EIPO (core/eipo.py) through the graph, one update per rollout.

A rollout is `rollout_steps` transitions from each of the run's `actors`, all acted with the
current weights version: the policy nodes act at most rollout_steps times per version and then
hold their next observation until the learner's next version arrives. A transition of another
version (a restarted policy, one that acted on) or beyond its actor's share is not used for the
update and is counted as stale. If a transition was lost the rollout could not fill: after
`rollout_timeout` seconds without a new one, the update runs on the steps every actor has (the
shortest share) and the rest counts as stale. The rest is the TD3 family's learner node:
authentication, lockstep acknowledgements, evaluation, checkpoints, run directory, restarts.

    python -m dexr_ros.bringup --algorithm eipo --actors 2
"""
import time
from dataclasses import replace

import numpy as np
import torch

from ..core.config import ON_POLICY, EipoConfig
from ..core.eipo import EipoActor, EipoLearner, Rollout, seeded_generator
from ..runners.onpolicy import EvalAgent
from .learner import LearnerNode
from .messages import Rejected, finite_vector
from .params import float_param, int_param
from .spin import run_node


class OnPolicyLearnerNode(LearnerNode):
    ALGORITHMS = ON_POLICY
    DEFAULT_HIDDEN = EipoConfig().hidden       # A.4.2: (64, 64)

    def declare_extra_params(self):
        return {'rollout_steps': int_param(
                    self, 'rollout_steps', EipoConfig().num_steps, "each actor's steps per "
                    'rollout (A.4.2: 32 envs x 32 steps; here the envs are the actors)', 1),
                'rollout_timeout': float_param(
                    self, 'rollout_timeout', 5.0, 'seconds without a transition before a '
                    'rollout that cannot fill is updated on as it is', 0.1, 3600.0)}

    def agent_config(self, agent, hidden, actors, extra):
        self.rollout_timeout = extra['rollout_timeout']
        return replace(agent, eipo=replace(agent.eipo, hidden=hidden, num_envs=actors,
                                           num_steps=extra['rollout_steps']))

    def build_core(self, precision):
        if precision != 'fp32':
            raise ValueError('eipo has no precision choice: it trains in fp32')
        self.learner = EipoLearner(self.obs_dim, self.act_dim, self.cfg.agent,
                                   seeded_generator(self.cfg.seed))
        self.buffer = None
        self.acting_copy = EipoActor(self.obs_dim, self.act_dim, self.cfg.agent.eipo.hidden)
        self.high = self.eval_env.action_space.high.astype(np.float32)
        self.shares = {a: [] for a in self.actor_ids}
        self.stale = 0
        self.last_arrival = time.monotonic()
        self.next_eval = self.cfg.eval_every or None
        self.create_timer(0.5, self.check_stalled)

    def evaluated_agent(self):
        return EvalAgent(self.learner, self.high)

    def weights_modules(self):
        return {'eipo': self.acting_copy.load_from(self.learner)}

    def diagnostic_values(self):
        return {**super().diagnostic_values(), 'stale transitions': self.stale,
                'rollout': ' '.join(f'{a}:{len(s)}' for a, s in self.shares.items()),
                'acting policy': self.learner.acting}

    def counters(self):
        return {**super().counters(), 'stale': self.stale}

    def restore_extra(self, counters):
        self.stale = int(counters.get('stale', 0))
        every = self.cfg.eval_every
        self.next_eval = (self.received // every + 1) * every if every else None

    # --- data in: a rollout per weights version ----------------------------------------------
    def consume(self, msg, obs, action, reward, next_obs):
        self.received += 1
        self.last_arrival = time.monotonic()
        share = self.shares[int(msg.actor_id)]
        if msg.policy_version != self.version or len(share) >= self.cfg.agent.eipo.num_steps:
            self.stale += 1       # acted with other weights than the ones being trained
        else:
            try:
                sample = finite_vector(msg.sample, self.act_dim, 'sample')
            except Rejected as e:
                self.reject('transition', f'{e} (eipo needs the Gaussian sample)')
            else:
                share.append((obs, sample, action, reward,
                              float(msg.terminated or msg.truncated), next_obs))
                if all(len(s) >= self.cfg.agent.eipo.num_steps for s in self.shares.values()):
                    self.update_on_rollout(self.cfg.agent.eipo.num_steps)
        if self.cfg.steps and self.received >= self.cfg.steps:
            self.finish()

    def check_stalled(self):
        sizes = [len(s) for s in self.shares.values()]
        if self.done or max(sizes) == 0 \
                or time.monotonic() - self.last_arrival < self.rollout_timeout:
            return
        if min(sizes) == 0:       # an actor gave nothing: start the rollout again
            self.stale += sum(sizes)
            for s in self.shares.values():
                s.clear()
            self.get_logger().warning('rollout restarted: an actor sent nothing for '
                                      f'{self.rollout_timeout:g} s')
            self.publish_weights()
        else:
            self.get_logger().warning(f'rollout cut to {min(sizes)} steps per actor: no '
                                      f'transition for {self.rollout_timeout:g} s')
            self.update_on_rollout(min(sizes))
        self.publish_status()

    def update_on_rollout(self, length):
        """EIPO's update on [length, actors] steps; then the next weights version."""
        lrn = self.learner
        self.stale += sum(len(s) - length for s in self.shares.values())
        cols = [torch.as_tensor(np.stack([np.stack([step[i] for step in s[:length]])
                                          for s in self.shares.values()], axis=1),
                                dtype=torch.float32) for i in range(6)]
        raw_obs, sample, env_action, reward, done, next_raw = cols        # [T, N, ...]
        t, n, o = raw_obs.shape
        obs = lrn.normalise(raw_obs.reshape(t * n, o).numpy()).view(t, n, o)
        with torch.no_grad():   # the weights acted with are the learner's own until this update
            logp = lrn.policies[lrn.acting].log_prob(obs, sample)
        rollout = Rollout(obs=obs, raw_obs=raw_obs, action=sample, env_action=env_action,
                          logp=logp, reward=reward, done=done, next_raw_obs=next_raw,
                          last_obs=lrn.normalise(next_raw[-1].numpy()))
        metrics = lrn.update(rollout)
        for s in self.shares.values():
            s.clear()
        now = time.monotonic()
        t0, r0 = self.rate_mark
        self.updates_per_second = 1.0 / max(1e-9, now - t0)    # rollouts (updates) per second
        env_rate = (self.received - r0) / max(1e-9, now - t0)
        self.rate_mark = (now, self.received)
        self.last_metrics = {k: float(v) for k, v in metrics.items()}
        self.run.log('train', {'env_steps': self.received, 'updates': lrn.updates,
                               'steps_per_second': env_rate, 'stale': self.stale,
                               'beta': lrn.beta, **self.last_metrics}, self.received)
        while self.next_eval is not None and self.received >= self.next_eval:
            self.evaluate_and_checkpoint(at=self.next_eval)
            self.next_eval += self.cfg.eval_every
        if not (self.cfg.steps and self.received >= self.cfg.steps):
            self.publish_weights()

    def finish(self):
        if self.done:
            return
        if any(self.shares.values()):
            self.stale += sum(len(s) for s in self.shares.values())   # a partial last rollout
            for s in self.shares.values():
                s.clear()
        super().finish()

    def train_step(self):
        raise AssertionError('the on-policy learner updates per rollout, not per transition')


def main(args=None):
    return run_node(OnPolicyLearnerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())
