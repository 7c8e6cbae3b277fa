"""The in-process runner of the on-policy baseline, EIPO (core/eipo.py): num_envs envs step in
lockstep, each rollout of num_steps is followed by one update (A.4.2), with the run directory
of the TD3-family runner (config, episodes/train/evaluations CSVs, TensorBoard, checkpoint).

    python -m dexr_ros.train --task Hopper --algorithm eipo --steps 100000

Evaluation rolls out pi_E's mean action (truncated to the bounds). It happens at the first
rollout boundary at or after each multiple of eval_every (a rollout is num_envs x num_steps env
steps), and the row says both: env_steps is the multiple, actual_env_steps where it ran.
"""
import sys
import time

import numpy as np
import torch

from ..core.config import is_maze, to_dict
from ..core.eipo import EipoLearner, Rollout, seeded_generator, to_bounds
from ..core.evaluation import eval_seed, evaluate
from ..core.tasks import make_task, task_info
from ..records.runio import RunDirectory


class EvalAgent:
    def __init__(self, learner, high):
        self.learner, self.high = learner, high

    def act(self, obs):
        return to_bounds(self.learner.mean_action(obs[None])[0], self.high)

    def q_value(self, obs, action):
        return torch.as_tensor(self.learner.value(obs))   # V_E^{pi_E}(s0): no Q in PPO


class EipoTrainer:
    def __init__(self, cfg, out_dir, progress=True, tensorboard=True, make_env=None,
                 use_intrinsic=True):
        self.cfg = cfg.validate()
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        custom = make_env is not None
        make_env = make_env or (lambda: make_task(cfg.task))
        e = cfg.agent.eipo
        self.has_success = (not custom) and task_info(cfg.task).has_success
        self.envs = [make_env() for _ in range(e.num_envs)]
        self.eval_env = make_env()
        space = self.envs[0].action_space
        self.high = space.high.astype(np.float32)
        if not np.allclose(space.low, -self.high):
            raise ValueError('only action spaces symmetric about 0 are supported')
        obs_dim, act_dim = self.envs[0].observation_space.shape[0], space.shape[0]
        gen = seeded_generator(cfg.seed)
        self.reset_seeds = [int(s) for s in np.random.SeedSequence(cfg.seed).generate_state(
            e.num_envs)]
        self.learner = EipoLearner(obs_dim, act_dim, cfg.agent, gen, use_intrinsic)
        self.run = RunDirectory(out_dir, to_dict(cfg), tensorboard=tensorboard)
        self.progress = progress
        self.episodes = 0
        self.last_eval = None

    def _evaluate(self, nominal, actual):
        res = evaluate(self.eval_env, EvalAgent(self.learner, self.high),
                       self.cfg.eval_episodes, self.cfg.agent.eipo.gamma,
                       seed=eval_seed(self.cfg.seed))
        row = {'env_steps': nominal, 'updates': self.learner.updates, **res,
               'actual_env_steps': actual}
        if not self.has_success:
            row['success_rate'] = float('nan')
        self.run.log('evaluations', row, nominal)
        self.last_eval = row

    def _checkpoint(self, t):
        self.run.save_checkpoint('eipo', config=to_dict(self.cfg),
                                 learner=self.learner.state_dict(), env_steps=t,
                                 episodes=self.episodes)

    def train(self):
        cfg, e, envs, lrn = self.cfg, self.cfg.agent.eipo, self.envs, self.learner
        n = len(envs)
        obs = np.stack([env.reset(seed=s)[0] for env, s in zip(envs, self.reset_seeds)])
        ep_ret, ep_len = np.zeros(n), np.zeros(n, np.int64)
        ep_succ = np.zeros(n, bool)
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=cfg.steps, unit='step', dynamic_ncols=True, file=sys.stderr)
        start, t, next_eval = time.monotonic(), 0, cfg.eval_every or None
        maze = is_maze(cfg.task)
        visits = []          # x, y of every collected observation (Figure 4a), mazes only
        while t < cfg.steps:
            steps = min(e.num_steps, -(-(cfg.steps - t) // n))
            cols = {k: [] for k in Rollout._fields if k != 'last_obs'}
            window_start = time.monotonic()
            for _ in range(steps):
                x, action, logp = lrn.act(obs)
                env_action = to_bounds(action.numpy(), self.high)
                rewards, dones = np.zeros(n, np.float32), np.zeros(n, np.float32)
                next_raw = np.empty_like(obs)
                for i, env in enumerate(envs):
                    o, r, term, trunc, info = env.step(env_action[i])
                    next_raw[i], rewards[i], dones[i] = o, r, float(term or trunc)
                    ep_ret[i] += r
                    ep_len[i] += 1
                    ep_succ[i] |= bool(info.get('success', False))
                if maze:
                    visits.append(obs[:, :2].astype(np.float32))
                for k, v in (('obs', x), ('raw_obs', obs.copy()), ('action', action),
                             ('env_action', env_action), ('logp', logp), ('reward', rewards),
                             ('done', dones), ('next_raw_obs', next_raw.copy())):
                    cols[k].append(torch.as_tensor(v, dtype=torch.float32))
                t += n
                obs = next_raw
                for i in np.flatnonzero(dones):
                    self.episodes += 1
                    self.run.log('episodes', {
                        'env_steps': t, 'episode': self.episodes, 'return': float(ep_ret[i]),
                        'length': int(ep_len[i]),
                        'success': int(ep_succ[i]) if self.has_success else float('nan'),
                        'policy': lrn.acting}, t)
                    obs[i] = envs[i].reset()[0]
                    ep_ret[i], ep_len[i], ep_succ[i] = 0.0, 0, False
                if bar is not None:
                    bar.update(n)
            ro = Rollout(**{k: torch.stack(v) for k, v in cols.items()},
                         last_obs=lrn.normalise(obs))
            metrics = lrn.update(ro)
            self.run.log('train', {'env_steps': t, 'updates': lrn.updates,
                                   'steps_per_second': steps * n / max(
                                       1e-9, time.monotonic() - window_start),
                                   **metrics}, t)
            while next_eval is not None and t >= next_eval:
                self._evaluate(next_eval, t)
                self._checkpoint(t)
                next_eval += cfg.eval_every
            if bar is not None and self.last_eval:
                bar.set_postfix({'ep': self.episodes, 'alpha': f'{lrn.alpha:.3f}',
                                 'eval_ret': f"{self.last_eval['mean_return']:.2f}"},
                                refresh=False)
        if bar is not None:
            bar.close()
        if self.last_eval is None or self.last_eval['actual_env_steps'] != t:
            if cfg.eval_episodes:
                self._evaluate(cfg.steps, t)
        self._checkpoint(t)
        if visits:
            np.savez_compressed(self.run.path / 'visits.npz', xy=np.concatenate(visits))
        self.run.close()
        return {'env_steps': t, 'episodes': self.episodes,
                'wall_seconds': time.monotonic() - start, 'final_eval': self.last_eval or {}}
