"""The in-process runner's training: K independent runs of one shape trained as one stacked
computation, each with its own env, buffer, streams, schedule, evaluation and run directory
(runners/resume.py checkpoints and resumes them)."""
import signal
import sys
import threading
import time
from collections import defaultdict
from dataclasses import fields
from pathlib import Path

import numpy as np
import torch

from ..core.algorithms import ReferenceAsPopulation
from ..core.collection import PopulationActing
from ..core.config import replace, to_dict
from ..core.population import PopulationLearner, network_bytes_estimate
from ..core.evaluation import eval_seed, evaluate_members
from ..core.replay import PHASE_INT, PopulationReplay, buffer_bytes, replay_capacity
from ..core.tasks import make_task, task_info
from ..core.truncation import TruncationSchedule
from ..records.runio import RunDirectory, time_left
from .resume import Checkpoints


def run_streams(seed, device='cpu'):
    """A run's independent random streams, spawned from SeedSequence(seed): network init,
    target-smoothing noise, replay sampling, DEXR's switch, exploration noise. No stream is
    shared between two uses, nor between runs with different seeds."""
    init, noise, sampler, switch, explore = np.random.SeedSequence(seed).spawn(5)

    def torch_gen(ss):
        g = torch.Generator(device=device)
        g.manual_seed(int(ss.generate_state(1, np.uint64)[0] >> np.uint64(1)))
        return g
    return {'init': torch_gen(init), 'noise': torch_gen(noise),
            'sampler': np.random.default_rng(sampler), 'switch': np.random.default_rng(switch),
            'explore': np.random.default_rng(explore)}


# Members may differ in these (and in agent.beta); everything else is the population's shape.
MEMBER_FIELDS = ('seed', 'truncation')
CLOCK_AFTER_UPDATES = 10     # training_steps_per_second leaves out the first updates


def check_population(cfgs):
    """Refuse, with one line, a population whose members are not runs of one shape."""
    if len(cfgs) == 0:
        raise ValueError('a population needs at least one member (K = 0)')
    shape = [replace(c, seed=0, truncation=cfgs[0].truncation,
                     agent=replace(c.agent, beta=0.0)) for c in cfgs]
    for i, c in enumerate(shape):
        c.validate()
        if c != shape[0]:
            diff = [f.name for f in fields(c) if getattr(c, f.name) != getattr(shape[0], f.name)]
            raise ValueError(f'population members must share their shape: member {i} differs '
                             f'from member 0 in {", ".join(diff)}')
    for i, c in enumerate(cfgs):
        c.validate()        # beta < 0, a bad schedule: refused here, member by member


def _mem_available():
    try:
        with open('/proc/meminfo') as f:
            for line in f:
                if line.startswith('MemAvailable:'):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def population_memory(cfgs, obs_dim, act_dim):
    """(bytes needed, bytes available or None): replay buffers plus networks."""
    cfg, k = cfgs[0], len(cfgs)
    need = buffer_bytes(k, obs_dim, act_dim, replay_capacity(cfg.steps)) \
        + network_bytes_estimate(obs_dim, act_dim, cfg.agent, k)
    return need, _mem_available()


def check_memory(cfgs, obs_dim, act_dim, say=print):
    need, avail = population_memory(cfgs, obs_dim, act_dim)
    gib = 2 ** 30
    msg = f'{len(cfgs)} member(s): replay + networks need about {need / gib:.2f} GiB'
    if avail is not None:
        msg += f' of {avail / gib:.1f} GiB available'
    if avail is not None and need > 0.9 * avail:
        raise MemoryError(f'population does not fit in memory: {msg}; use fewer members '
                          'or a smaller step budget')
    say(msg)
    return need

class PopulationTrainer(Checkpoints):
    """K independent runs of one shape (seeds x beta x truncation schedules) in one process.

    Each member has its own env, buffer, streams, schedule, evaluation, run directory and
    checkpoint; their networks train as one stacked computation (PopulationLearner). A
    population of one is the single run (Trainer).
    """

    def __init__(self, cfgs, out_dirs, progress=True, tensorboard=True, precision='fp32',
                 device='cpu', say=None, resume=False, replay_from=None, replayed=0,
                 replay_check=None):
        """replay_from: a rosbag2 bag whose transitions fill every member's buffer before
        training (offline data as a warm start; checked like any transition). replay_check:
        check_tag(cdr) of bags.transitions, the rows' tags against the recording run's keys
        (the train command builds it from --replay-key-dir); None: checked for form only.
        replayed: how many a resumed run holds (its buffer keeps room for them)."""
        cfgs = list(cfgs)
        check_population(cfgs)
        if len(out_dirs) != len(cfgs):
            raise ValueError(f'{len(out_dirs)} run directories for {len(cfgs)} members')
        if device != 'cpu' and not torch.cuda.is_available():
            raise ValueError(f'device {device!r} asked for, but torch sees no GPU')
        self.cfgs, self.cfg, self.k = cfgs, cfgs[0], len(cfgs)
        self.say = say
        if self.cfg.threads > 0:
            torch.set_num_threads(self.cfg.threads)
        self.info = task_info(self.cfg.task)
        self.envs = [make_task(c.task) for c in cfgs]
        self.eval_envs = [make_task(c.task) for c in cfgs]
        env = self.envs[0]
        high = env.action_space.high.astype(np.float32)
        if not np.allclose(env.action_space.low, -high):
            raise ValueError('only action spaces symmetric about 0 are supported')
        obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
        check_memory(cfgs, obs_dim, act_dim, say or (lambda m: None))
        streams = [run_streams(c.seed, device) for c in cfgs]
        self.streams = streams
        self.out_dirs = [Path(d) for d in out_dirs]
        self.precision = precision
        self.device = device
        if self.cfg.agent.impl == 'reference':
            if self.k > 1 or precision != 'fp32' or device != 'cpu':
                raise ValueError('the reference learner trains one fp32 run on the CPU; use '
                                 '--impl fast for populations, bf16 or cuda')
            self.learner = ReferenceAsPopulation(obs_dim, act_dim, high, self.cfg.agent,
                                                 self.cfg.seed)
        else:
            self.learner = PopulationLearner(
                obs_dim, act_dim, high, [c.agent for c in cfgs],
                generators=[s['init'] for s in streams],
                noise_generators=[s['noise'] for s in streams], precision=precision,
                device=device)
        rows = []
        if replay_from is not None:
            from ..records.bags import transitions
            rows, refused = transitions(replay_from, obs_dim, act_dim, replay_check)
            (say or print)(f'{replay_from}: {len(rows)} transitions into the replay buffer'
                           + (f'; refused {refused}' if refused else '')
                           + ('' if replay_check else " (checked for form only, not for "
                              "their actors' tags: --replay-key-dir)"))
        self.replayed = len(rows) or int(replayed)
        self.buffer = PopulationReplay(self.k, obs_dim, act_dim,
                                       replay_capacity(self.cfg.steps + self.replayed),
                                       [s['sampler'] for s in streams])
        for obs, act, reward, nxt, term, phase in rows:     # the same data for every member
            self.buffer.add(*(np.broadcast_to(x, (self.k, *np.shape(x))) for x in
                              (obs, act, reward, nxt, term, phase)))
        self.schedules = [TruncationSchedule(c.truncation) for c in cfgs]
        self.acting = PopulationActing(self.learner, self.schedules, high,
                                       self.cfg.agent.td3.expl_noise, self.cfg.start_steps,
                                       [s['switch'] for s in streams],
                                       [s['explore'] for s in streams])
        extra = {'precision': precision, 'device': device, 'population': self.k}
        self.runs = [RunDirectory(out, {**to_dict(c), **extra}, tensorboard=tensorboard,
                                  resume=resume)
                     for c, out in zip(cfgs, out_dirs)]
        self.progress = progress
        self.episodes = [0] * self.k
        self.last_eval = None
        self.t = 0                   # the next step; a resumed run starts where it stopped
        self.obs = None

    def _evaluate(self, t):
        lrn = self.learner
        agent = lrn.names.index(lrn.spec.evaluated)
        results = evaluate_members(
            self.eval_envs, lambda obs: lrn.act(obs, [agent] * self.k),
            lambda obs, a: lrn.q_value(obs, a, agent).cpu().numpy(),
            self.cfg.eval_episodes, self.cfg.agent.td3.gamma,
            [eval_seed(c.seed) for c in self.cfgs])
        rows = []
        for run, res in zip(self.runs, results):
            row = {'env_steps': t, 'updates': lrn.updates, **res}
            if not self.info.has_success:
                row['success_rate'] = float('nan')
            run.log('evaluations', row, t)
            rows.append(row)
        self.last_eval = rows
        return rows


    def _save_visits(self):
        """Where the collected data went (Figure 4a): x, y of every stored transition and who
        acted, in collection order."""
        n = len(self.buffer)
        for k, run in enumerate(self.runs):
            run.save_visits(self.buffer.obs[k, :n], self.buffer.phase[k, :n])

    def _log_episode(self, k, t, ep_return, ep_len, ep_success):
        sel = self.acting.selectors[k]
        self.episodes[k] += 1
        self.runs[k].log('episodes', {
            'env_steps': t + 1, 'episode': self.episodes[k], 'return': ep_return,
            'length': ep_len,
            'success': int(ep_success) if self.info.has_success else float('nan'),
            'ext_steps': sel.ext_steps, 'switched': int(sel.switched),
            'truncation_p': self.schedules[k].p}, t + 1)

    def train(self, stop_after=None):
        """Train to the budget (or, with stop_after, return None right after the checkpoint
        of that step, as an interrupted run would have left it)."""
        cfg, envs, k = self.cfg, self.envs, self.k
        if self.obs is None:       # a fresh run (a resumed one has its episodes in flight)
            self.obs = np.stack([env.reset(seed=c.seed)[0] for env, c in zip(envs, self.cfgs)])
            for m in range(k):
                self.acting.begin_episode(m)
            self.ep_return, self.ep_len = np.zeros(k), np.zeros(k, np.int64)
            self.ep_success = np.zeros(k, bool)
        obs, ep_return, ep_len, ep_success = self.obs, self.ep_return, self.ep_len, \
            self.ep_success
        next_obs, rewards = np.empty_like(obs), np.zeros(k, np.float32)
        terms, dones = np.zeros(k, bool), np.zeros(k, bool)
        window = defaultdict(list)
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=cfg.steps, initial=self.t, unit='step', dynamic_ncols=True,
                       file=sys.stderr)
        start = time.monotonic()
        # (time, step) of the log window's start: a run resumed mid-window logs a short one.
        window_start = self._progress_mark = (start, self.t)
        self._int_in_window = np.zeros(k)
        # Ctrl-C is taken at the next step boundary, so the checkpoint it writes is exact.
        self._interrupted = False
        previous = None
        if threading.current_thread() is threading.main_thread():
            previous = signal.signal(signal.SIGINT,
                                     lambda *_: setattr(self, '_interrupted', True))
        try:
            t = self._loop(cfg, envs, k, obs, ep_return, ep_len, ep_success, next_obs, rewards,
                           terms, dones, window, bar, window_start, stop_after)
        except KeyboardInterrupt:
            if bar is not None:
                bar.close()
            # Ctrl-C: everything up to this step is kept, and --resume continues from it.
            self._checkpoint(self.t)
            for run in self.runs:
                run.close()
            raise
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        if t is None:
            for run in self.runs:
                run.close()
            return None
        if bar is not None:
            bar.close()
        return self._finish(start, self._learning_clock)

    def _loop(self, cfg, envs, k, obs, ep_return, ep_len, ep_success, next_obs, rewards, terms,
              dones, window, bar, window_start, stop_after):
        # (time, step) from which training_steps_per_second counts: the first updates (the
        # allocator's warm-up, impl compiled's compilation) are left out.
        clock_step = cfg.start_steps + CLOCK_AFTER_UPDATES
        self._learning_clock = (time.monotonic(), self.t) if self.t > clock_step else None
        for t in range(self.t, cfg.steps):
            self.t = t
            if self._interrupted:
                raise KeyboardInterrupt
            if t == clock_step:
                self._learning_clock = (time.monotonic(), t)
            actions, phases = self.acting.step(obs, t)
            self._int_in_window += phases == PHASE_INT
            for m, env in enumerate(envs):
                o, r, term, trunc, info = env.step(actions[m])
                next_obs[m], rewards[m], terms[m], dones[m] = o, r, term, term or trunc
                ep_success[m] |= bool(info.get('success', False))
            self.buffer.add(obs, actions, rewards, next_obs, terms, phases)
            ep_return += rewards
            ep_len += 1
            obs[:] = next_obs

            if t >= cfg.start_steps:
                batch = self.buffer.sample(cfg.agent.td3.batch_size, self.device)
                for key, value in self.learner.update(batch).items():
                    window[key].append(value)

            for m in np.flatnonzero(dones):
                self._log_episode(m, t, float(ep_return[m]), int(ep_len[m]), ep_success[m])
                obs[m] = envs[m].reset()[0]
                self.acting.begin_episode(m)
                ep_return[m], ep_len[m], ep_success[m] = 0.0, 0, False

            if cfg.log_every and (t + 1) % cfg.log_every == 0:
                now = time.monotonic()
                if window:
                    self._log_window(window, t, t + 1 - window_start[1], max(
                        1e-9, now - window_start[0]))
                    window.clear()
                window_start = (now, t + 1)     # the warm-up's windows are timed too
                self._int_in_window[:] = 0

            if cfg.eval_every and (t + 1) % cfg.eval_every == 0:
                self._evaluate(t + 1)
                self.t = t + 1
                self._checkpoint(t + 1)
                if bar is None and self.say is not None:
                    self.say(self._progress_line(t + 1))
                if stop_after is not None and t + 1 >= stop_after:
                    return None
            if bar is not None:
                bar.update(1)
                if (t + 1) % 500 == 0:
                    post = {'ep': sum(self.episodes), 'p': f'{self.schedules[0].p:.4f}'}
                    if self.last_eval:
                        post['eval_ret'] = '{:.2f}'.format(
                            np.mean([r['mean_return'] for r in self.last_eval]))
                        if self.info.has_success:
                            post['eval_succ'] = '{:.2f}'.format(
                                np.mean([r['success_rate'] for r in self.last_eval]))
                    bar.set_postfix(post, refresh=False)
        self.t = cfg.steps
        return cfg.steps

    def _progress_line(self, t):
        """One line per evaluation for a run without a progress bar (a grid's log)."""
        # The rate since the previous line (as train.csv's is per window), so a pause or a
        # slower stretch shows where it happened instead of being averaged in.
        (t0, s0), now = self._progress_mark, time.monotonic()
        rate = (t - s0) / max(1e-9, now - t0)
        self._progress_mark = (now, t)
        key, name = ('success_rate', 'success') if self.info.has_success else \
            ('mean_return', 'return')
        score = np.mean([r[key] for r in self.last_eval])
        # Random start steps run ~20x faster than learning ones: no estimate from them.
        eta = time_left(self.cfg.steps - t, rate) if t > self.cfg.start_steps else \
            'random start steps, no estimate yet'
        eta = f', {eta}' if eta else ''
        return (f'{self.cfg.task} {self.cfg.agent.algorithm} x{self.k}: step {t}/'
                f'{self.cfg.steps} ({rate:.1f} steps/s{eta}), eval {name} {score:.2f} '
                f'(mean of {self.k})')

    def _log_window(self, window, t, steps, seconds):
        # One host sync per key per log window, not per step. steps_per_second is each
        # member's rate over this window (the learner node's updates/s is windowed too);
        # int_share the share of its env steps that int acted (DEXR: is the switch active?).
        rate = steps / seconds
        means = {key: torch.stack(v).mean(dim=0).cpu() for key, v in window.items()}
        for m, run in enumerate(self.runs):
            row = {'env_steps': t + 1, 'updates': self.learner.updates,
                   'steps_per_second': rate, 'beta': self.learner.beta_values[m],
                   'int_share': float(self._int_in_window[m]) / max(1, steps)}
            row.update({key: float(v[m]) for key, v in sorted(means.items())})
            row.update({f'buffer_{key}': v for key, v in self.buffer.phase_counts(m).items()})
            run.log('train', row, t + 1)

    def _finish(self, start, learning_clock):
        cfg, k = self.cfg, self.k
        end = time.monotonic()
        learning = {}
        if learning_clock is not None and end > learning_clock[0]:
            # Env steps per second (of each member) once every step is followed by an update.
            learning['training_steps_per_second'] = (cfg.steps - learning_clock[1]) / (
                end - learning_clock[0])
        if cfg.eval_every and cfg.steps % cfg.eval_every == 0 and self.last_eval:
            finals = self.last_eval            # the loop has just evaluated this very step
        else:
            finals = self._evaluate(cfg.steps) if cfg.eval_episodes else [{}] * k
        self._checkpoint(cfg.steps)
        if self.info.family == 'PointMaze':
            self._save_visits()
        for run in self.runs:
            run.close()
        wall = time.monotonic() - start
        return [{'env_steps': cfg.steps, 'episodes': self.episodes[m], 'wall_seconds': wall,
                 'final_eval': finals[m], 'population': k, **learning} for m in range(k)]


class Trainer(PopulationTrainer):
    """One run: a population of one (the same code path, so a member equals its single run)."""

    def __init__(self, cfg, out_dir, progress=True, tensorboard=True, precision='fp32',
                 device='cpu'):
        super().__init__([cfg], [out_dir], progress, tensorboard, precision, device)

    def train(self):
        return super().train()[0]
