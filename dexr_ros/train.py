"""In-process runner: one env, the core's learner, one gradient step per env step (no ROS).

    python -m dexr_ros.train --task PointMaze-MediumUMaze --algorithm dexr --steps 20000

It is also the baseline that the ROS graph's overhead is measured against.
"""
import argparse
import math
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch
import yaml

from .core.algorithms import make_learner
from .core.collection import ActingPolicy
from .core.config import ALGORITHMS, INTRINSIC_MODELS, RunConfig, from_dict, replace, to_dict
from .core.evaluation import evaluate
from .core.replay import ReplayBuffer
from .core.tasks import TASK_IDS, make_task, paper_truncation, task_info
from .core.truncation import TruncationSchedule
from .runio import RunDirectory


def seed_everything(seed):
    np.random.seed(seed)
    torch.manual_seed(seed)


def build_learner(cfg, env):
    high = env.action_space.high.astype(np.float32)
    if not np.allclose(env.action_space.low, -high):
        raise ValueError('only action spaces symmetric about 0 are supported')
    return make_learner(env.observation_space.shape[0], env.action_space.shape[0], high, cfg.agent)


class Trainer:
    """Collect with the algorithm's phase logic, train every step, evaluate every N steps."""

    def __init__(self, cfg, out_dir, progress=True, tensorboard=True):
        self.cfg = cfg.validate()
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        seed_everything(cfg.seed)
        self.info = task_info(cfg.task)
        self.env = make_task(cfg.task)
        self.eval_env = make_task(cfg.task)
        self.env.action_space.seed(cfg.seed)
        self.learner = build_learner(cfg, self.env)
        obs_dim, act_dim = self.env.observation_space.shape[0], self.env.action_space.shape[0]
        self.buffer = ReplayBuffer(obs_dim, act_dim, capacity=max(1, min(cfg.steps, 1_000_000)),
                                   seed=cfg.seed)
        self.schedule = TruncationSchedule(cfg.truncation)
        # The same acting code as the policy node, on the learner's own actor modules.
        self.policy = ActingPolicy(cfg.agent.algorithm, self.learner.actors(), self.schedule,
                                   self.env.action_space.high, cfg.agent.td3.expl_noise,
                                   cfg.start_steps, seed=cfg.seed + 1)
        self.run = RunDirectory(out_dir, to_dict(cfg), tensorboard=tensorboard)
        self.progress = progress
        self.episodes = 0
        self.last_eval = None

    def _evaluate(self, t):
        agent = self.learner.agents[self.learner.spec.evaluated]
        res = evaluate(self.eval_env, agent, self.cfg.eval_episodes, self.cfg.agent.td3.gamma,
                       seed=10_000 + self.cfg.seed)
        row = {'env_steps': t, 'updates': self.learner.updates, **res}
        if not self.info.has_success:
            row['success_rate'] = float('nan')
        self.run.log('evaluations', row, t)
        self.last_eval = row
        return row

    def _checkpoint(self, t):
        self.run.save_checkpoint({'env_steps': t, 'episodes': self.episodes,
                                  'learner': self.learner.state_dict(),
                                  'schedule': self.schedule.state_dict(),
                                  'config': to_dict(self.cfg)})

    def _save_visits(self):
        """Where the collected data went (Figure 4a): x, y of every stored transition and who
        acted, in collection order."""
        n = len(self.buffer)
        np.savez_compressed(self.run.path / 'visits.npz', xy=self.buffer.obs[:n, :2],
                            phase=self.buffer.phase[:n])

    def train(self):
        cfg, env = self.cfg, self.env
        obs, _ = env.reset(seed=cfg.seed)
        self.policy.begin_episode()
        ep_return, ep_len, ep_success = 0.0, 0, False
        window = defaultdict(list)
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=cfg.steps, unit='step', dynamic_ncols=True, file=sys.stderr)
        start = time.monotonic()
        learning_start = None
        for t in range(cfg.steps):
            if t == cfg.start_steps:
                learning_start = time.monotonic()
            action, phase = self.policy.step(obs)
            next_obs, reward, terminated, truncated, info = env.step(action)
            self.buffer.add(obs, action, reward, next_obs, terminated, phase)
            ep_return += reward
            ep_len += 1
            ep_success = ep_success or bool(info.get('success', False))
            obs = next_obs

            if t >= cfg.start_steps:
                batch = self.buffer.sample(cfg.agent.td3.batch_size)
                for key, value in self.learner.update(batch).items():
                    window[key].append(value)

            if terminated or truncated:
                self.episodes += 1
                self.run.log('episodes', {
                    'env_steps': t + 1, 'episode': self.episodes, 'return': ep_return,
                    'length': ep_len,
                    'success': int(ep_success) if self.info.has_success else float('nan'),
                    'ext_steps': self.policy.selector.ext_steps,
                    'switched': int(self.policy.selector.switched),
                    'truncation_p': self.schedule.p}, t + 1)
                self.policy.end_episode()
                obs, _ = env.reset()
                self.policy.begin_episode()
                ep_return, ep_len, ep_success = 0.0, 0, False

            if cfg.log_every and (t + 1) % cfg.log_every == 0 and window:
                # One host sync per key per log window, not per step.
                row = {'env_steps': t + 1, 'updates': self.learner.updates,
                       'steps_per_second': (t + 1) / max(1e-9, time.monotonic() - start),
                       'beta': self.learner.beta}
                row.update({k: float(torch.stack(v).mean()) for k, v in sorted(window.items())})
                row.update({f'buffer_{k}': v for k, v in self.buffer.phase_counts().items()})
                self.run.log('train', row, t + 1)
                window.clear()

            if cfg.eval_every and (t + 1) % cfg.eval_every == 0:
                self._evaluate(t + 1)
                self._checkpoint(t + 1)
            if bar is not None:
                bar.update(1)
                if (t + 1) % 500 == 0:
                    post = {'ep': self.episodes, 'p': f'{self.schedule.p:.4f}'}
                    if self.last_eval:
                        post['eval_ret'] = f"{self.last_eval['mean_return']:.2f}"
                        if self.info.has_success:
                            post['eval_succ'] = f"{self.last_eval['success_rate']:.2f}"
                    bar.set_postfix(post, refresh=False)
        if bar is not None:
            bar.close()
        end = time.monotonic()
        learning = {}
        if learning_start is not None and end > learning_start:
            # Env steps per second once every step is followed by an update.
            learning['training_steps_per_second'] = (cfg.steps - cfg.start_steps) / (
                end - learning_start)
        if cfg.eval_every and cfg.steps % cfg.eval_every == 0 and self.last_eval:
            final = self.last_eval            # the loop has just evaluated this very step
        else:
            final = self._evaluate(cfg.steps) if cfg.eval_episodes else {}
        self._checkpoint(cfg.steps)
        if self.info.family == 'PointMaze':
            self._save_visits()
        self.run.close()
        return {'env_steps': cfg.steps, 'episodes': self.episodes,
                'wall_seconds': time.monotonic() - start, 'final_eval': final, **learning}


def build_parser():
    p = argparse.ArgumentParser(prog='python -m dexr_ros.train',
                                description=__doc__.split('\n')[0])
    p.add_argument('--config', help='YAML file with RunConfig fields (flags override it)')
    p.add_argument('--task', help=f'one of {", ".join(TASK_IDS)}')
    p.add_argument('--algorithm', choices=ALGORITHMS)
    p.add_argument('--intrinsic', choices=INTRINSIC_MODELS)
    p.add_argument('--beta', type=float, help='intrinsic reward scale (Eq. 7)')
    p.add_argument('--truncation-p', type=float, help='initial truncation probability p')
    p.add_argument('--truncation-p-final', type=float, help='floor of p')
    p.add_argument('--truncation-decay', type=float, help='per-episode multiplicative decay of p')
    p.add_argument('--paper-truncation', action='store_true',
                   help="use the task's A.5 truncation schedule")
    p.add_argument('--steps', type=int, help='env step budget')
    p.add_argument('--start-steps', type=int, help='uniformly random actions first')
    p.add_argument('--eval-every', type=int)
    p.add_argument('--eval-episodes', type=int)
    p.add_argument('--hidden', type=int, nargs='+', help='actor/critic widths, e.g. 256 256')
    p.add_argument('--impl', choices=['fast', 'reference'],
                   help='learner implementation (default fast; reference is the plain one)')
    p.add_argument('--seed', type=int)
    p.add_argument('--threads', type=int, help='torch threads (0: torch default)')
    p.add_argument('--out', help='run directory (default runs/<task>-<algorithm>-s<seed>)')
    p.add_argument('--no-progress', action='store_true')
    return p


def config_from_args(args):
    cfg = RunConfig()
    if args.config:
        with open(args.config) as f:
            cfg = from_dict(RunConfig, yaml.safe_load(f))
    names = ('task', 'steps', 'seed', 'start_steps', 'eval_every', 'eval_episodes', 'threads')
    top = {k: getattr(args, k) for k in names if getattr(args, k) is not None}
    cfg = replace(cfg, **top)
    agent = cfg.agent
    if args.algorithm:
        agent = replace(agent, algorithm=args.algorithm)
    if args.beta is not None:
        agent = replace(agent, beta=args.beta)
    if args.impl:
        agent = replace(agent, impl=args.impl)
    if args.intrinsic:
        agent = replace(agent, intrinsic=replace(agent.intrinsic, model=args.intrinsic))
    if args.hidden:
        agent = replace(agent, td3=replace(agent.td3, hidden=tuple(args.hidden)))
    trunc = paper_truncation(cfg.task) if args.paper_truncation else cfg.truncation
    for name in ('truncation_p', 'truncation_p_final', 'truncation_decay'):
        if getattr(args, name) is not None:
            trunc = replace(trunc, **{name: getattr(args, name)})
    cfg = replace(cfg, agent=agent, truncation=trunc).validate()
    task_info(cfg.task)  # refuses an unknown task id with the list of known ones
    return cfg


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        cfg = config_from_args(args)
    except (ValueError, TypeError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    out = Path(args.out or f'runs/{cfg.task}-{cfg.agent.algorithm}-s{cfg.seed}')
    summary = Trainer(cfg, out, progress=not args.no_progress).train()
    final = summary['final_eval']
    msg = f"done: {summary['env_steps']} steps, {summary['episodes']} episodes in " \
          f"{summary['wall_seconds']:.0f} s; run directory {out}"
    if final:
        msg += f"; final eval return {final['mean_return']:.3f}"
        if not math.isnan(final['success_rate']):
            msg += f", success {final['success_rate']:.2f}"
    print(msg)
    return 0


if __name__ == '__main__':
    sys.exit(main())
