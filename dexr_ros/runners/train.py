"""In-process runner: one env, the core's learner, one gradient step per env step (no ROS).

    python -m dexr_ros.train --task PointMaze-MediumUMaze --algorithm dexr --steps 20000

It is also the baseline that the ROS graph's overhead is measured against.
"""
import argparse
import math
import signal
import sys
import threading
import time
from collections import defaultdict
from dataclasses import fields
from pathlib import Path

import numpy as np
import torch
import yaml

from ..core.algorithms import ReferenceAsPopulation
from ..core.collection import PopulationActing
from ..core.config import ON_POLICY, PRECISIONS, RunConfig, from_dict, replace, to_dict
from ..core.evaluation import eval_seed, evaluate_members
from ..core.population import PopulationLearner, network_bytes_estimate
from ..core.replay import PHASE_INT, PopulationReplay, buffer_bytes, replay_capacity
from ..core.tasks import env_state, make_task, set_env_state, task_info
from ..core.truncation import TruncationSchedule
from ..core.options import add_replay_flags, add_run_flags, flags_given
from ..core.resolve import resolve_run, split_record
from ..records.host import cpu_description, precision_warning, resolve_precision
from ..records.runio import RunDirectory, WriteFailed, load_arrays, load_checkpoint, time_left


def _run_record(out_dir):
    try:
        return yaml.safe_load((Path(out_dir) / 'config.yaml').read_text()) or {}
    except OSError:
        return {}


def _trained_device(ckpt, out_dir):
    if 'device' in ckpt:
        return str(ckpt['device'])
    return str(_run_record(out_dir).get('device', 'cpu'))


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


def population_checkpoints(out_dirs):
    """(run directories, their checkpoints) of a population to resume: one member's directory
    names its whole population; every member must have a checkpoint with resume state."""
    def read(d):
        path = Path(d) / 'checkpoint.pt'
        if not path.is_file():
            raise ValueError(f'nothing to resume in {d}: it has no checkpoint.pt')
        ckpt = load_checkpoint(path)
        if 'resume' not in ckpt and not ckpt['graph']:
            raise ValueError(f'{d}: its checkpoint has no resume state (the reference '
                             'learner, or an env that cannot be snapshot mid-episode: '
                             'only MuJoCo tasks can)')
        return ckpt
    ckpts = [read(d) for d in out_dirs]
    if ckpts[0]['graph']:
        return list(out_dirs), ckpts           # a graph run: one run, one learner
    members = ckpts[0]['resume']['population']
    if len(out_dirs) == 1 and len(members) > 1:
        return members, [read(d) for d in members]
    if len(members) != len(out_dirs):
        raise ValueError(f'{out_dirs[0]} trained in a population of {len(members)}; '
                         f'resume all {len(members)} together, not {len(out_dirs)}')
    return list(out_dirs), ckpts


def check_longer_budget(out_dirs, ckpts, cfgs, steps):
    """Refuse to continue a run to `steps` where the result would not be the longer run's."""
    for d, c, cfg in zip(out_dirs, ckpts, cfgs):
        t = c['resume']['t']
        if steps < t:
            raise ValueError(f'{d} is at step {t}; it cannot continue to {steps}')
        if t > replay_capacity(cfg.steps):
            # A larger buffer cannot bring back what a full one overwrote.
            raise ValueError(f'{d}: its replay buffer dropped transitions, so a '
                             'longer run would not equal one with the larger budget')


class PopulationTrainer:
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

    def _checkpoint(self, t):
        """Each member's run directory: weights and optimizers, and all a resume needs to
        continue exactly (replay.npz, generators, the env mid-episode, CSV sizes)."""
        resumable = self.cfg.agent.impl != 'reference'
        envs = []
        if resumable:
            try:
                envs = [env_state(env) for env in self.envs]
            except ValueError:
                resumable = False    # an env we cannot snapshot mid-episode: weights only
        for k, (run, cfg) in enumerate(zip(self.runs, self.cfgs)):
            state = {'env_steps': t, 'episodes': self.episodes[k],
                     'learner': self.learner.member_state_dict(k),
                     'schedule': self.schedules[k].state_dict(), 'config': to_dict(cfg),
                     'precision': self.precision, 'device': self.device}
            if resumable:
                run.flush()
                state['resume'] = self._resume_state(k, t, run, envs[k])
                run.save_arrays('replay.npz', self.buffer.member_state_dict(k))
            run.save_checkpoint(state)

    def _resume_state(self, k, t, run, env):
        return {'t': t, 'population': [str(d) for d in self.out_dirs],
                'replayed': self.replayed,
                'noise': self.streams[k]['noise'].get_state(),
                'sampler': self.buffer.sampler_state(k),
                'selector': self.acting.selectors[k].state_dict(),
                'explore': self.acting.explore[k].state_dict(),
                'env': env, 'obs': torch.as_tensor(self.obs[k]),
                'episode': {'return': float(self.ep_return[k]), 'length': int(self.ep_len[k]),
                            'success': bool(self.ep_success[k])},
                'csv_sizes': run.csv_sizes(), 'last_eval': self.last_eval_of(k)}

    def last_eval_of(self, k):
        return None if self.last_eval is None else dict(self.last_eval[k])

    @classmethod
    def resume(cls, out_dirs, progress=True, tensorboard=True, say=None, steps=None):
        """Continue a population (or a single run) from its members' last checkpoints, so
        that the result equals the uninterrupted run (fp32). With `steps`, a run continues
        to that larger budget (a finished one too): equal to a run given that budget from
        the start where nothing else depends on the budget (the caller checks that)."""
        out_dirs, ckpts = population_checkpoints(out_dirs)
        cfgs = [from_dict(RunConfig, c['config']) for c in ckpts]
        if ckpts[0]['graph']:
            return cls.continue_graph_run(out_dirs[0], ckpts[0], cfgs[0], progress,
                                          tensorboard, say, steps)
        if steps is not None:
            check_longer_budget(out_dirs, ckpts, cfgs, steps)
            cfgs = [replace(c, steps=int(steps)) for c in cfgs]
        # The device it trained on (an older checkpoint: its run's config.yaml says); a GPU run
        # resumed on a host without one is refused, not moved to the CPU unasked.
        self = cls(cfgs, out_dirs, progress, tensorboard, ckpts[0].get('precision', 'fp32'),
                   _trained_device(ckpts[0], out_dirs[0]), say=say, resume=True,
                   replayed=ckpts[0]['resume'].get('replayed', 0))
        self.learner.load_member_states([c['learner'] for c in ckpts])
        replays = [load_arrays(Path(d) / 'replay.npz') for d in out_dirs]
        # A buffer that filled its capacity exactly wrapped its ptr to 0; a larger one (a
        # longer budget) goes on writing after what it holds.
        self.buffer.load_member_states(
            replays, ptr=None if steps is None else len(replays[0]['reward']))
        states = [c['resume'] for c in ckpts]
        for k, (ckpt, state) in enumerate(zip(ckpts, states)):
            self.load_member_state(k, ckpt, state)
        self.load_episodes_in_flight(states)
        return self

    @classmethod
    def continue_graph_run(cls, out_dir, ckpt, cfg, progress=True, tensorboard=True, say=None,
                           steps=None):
        """A run the ROS graph trained (its learner node's checkpoint), continued in-process:
        its learner, replay, env steps and episodes go on; the episode in flight, the
        generators and the actors' state were the nodes' and start afresh here."""
        t = int(ckpt['counters']['received'])
        if steps is not None:
            if steps < t:
                raise ValueError(f'{out_dir} is at step {t}; it cannot continue to {steps}')
            cfg = replace(cfg, steps=int(steps))
        if cfg.agent.algorithm in ON_POLICY or cfg.agent.impl == 'reference':
            raise ValueError(f'{out_dir}: only the fast or compiled learner of a graph run '
                             'continues in-process')
        record = _run_record(out_dir)
        self = cls([cfg], [out_dir], progress, tensorboard, record.get('precision', 'fp32'),
                   'cpu', say=say, resume=True)
        self.learner.load_member_states([ckpt['learner']])
        if (Path(out_dir) / 'replay.npz').is_file():
            self.buffer.load_member_states([load_arrays(Path(out_dir) / 'replay.npz')])
        self.t, self.episodes[0] = t, int(ckpt['counters']['episodes'])
        self.acting.explore[0].steps = t        # the graph's warm-up is behind it
        return self

    def load_member_state(self, k, ckpt, state):
        """Member k's streams, schedule, switch, exploration, env and CSVs as its checkpoint
        left them (what _checkpoint saved beside the learner's and the buffer's own)."""
        self.runs[k].truncate_csvs(state['csv_sizes'])
        self.streams[k]['noise'].set_state(state['noise'])
        self.buffer.load_sampler_state(k, state['sampler'])
        if 'config' in ckpt['schedule']:      # (a checkpoint before p followed the steps:
            self.schedules[k].load_state_dict(ckpt['schedule'])   # its config's schedule)
        self.acting.selectors[k].load_state_dict(state['selector'])
        self.acting.explore[k].load_state_dict(state['explore'])
        self.episodes[k] = ckpt['episodes']
        self.envs[k].reset(seed=self.cfgs[k].seed)
        set_env_state(self.envs[k], state['env'])

    def load_episodes_in_flight(self, states):
        """The step, every member's episode in flight and its last evaluation."""
        self.t = states[0]['t']
        self.obs = np.stack([r['obs'].numpy() for r in states])
        self.ep_return = np.array([r['episode']['return'] for r in states])
        self.ep_len = np.array([r['episode']['length'] for r in states], np.int64)
        self.ep_success = np.array([r['episode']['success'] for r in states], bool)
        if all(r['last_eval'] is not None for r in states):
            self.last_eval = [r['last_eval'] for r in states]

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


def build_parser():
    p = argparse.ArgumentParser(prog='python -m dexr_ros.train',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--config', help='YAML file with RunConfig fields (flags override it)')
    # Every RunConfig field's flag, from the one table the bringup and the nodes share.
    add_run_flags(p)
    p.add_argument('--paper-truncation', action='store_true',
                   help="use the task's A.5 truncation schedule even if --config sets one "
                   '(the default otherwise)')
    p.add_argument('--seeds', type=int, nargs='+',
                   help='train one member per seed (x --betas) as one population')
    p.add_argument('--betas', type=float, nargs='+',
                   help='train one member per beta (x --seeds) as one population')
    p.add_argument('--precision', choices=(*PRECISIONS, 'auto'),
                   help='matmul precision (default auto: bf16 where the host has AMX or the '
                   'device is a GPU, fp32 elsewhere and for eipo): bf16 keeps fp32 masters, '
                   'Adam state and losses (shown to learn as fp32 does: docs/results.md, '
                   'bf16-check)')
    p.add_argument('--device', help='cpu (default) or cuda')
    p.add_argument('--out', help='run directory (default runs/<task>-<algorithm>-s<seed>); '
                   'for a population, the folder of its members (default runs/)')
    p.add_argument('--resume', metavar='RUN_DIR',
                   help='continue an interrupted run (any member of a population resumes all '
                   'of it) from its last checkpoint; with --steps, a finished run goes on '
                   'to that larger budget; other options are ignored')
    add_replay_flags(p)
    p.add_argument('--no-progress', action='store_true')
    return p


def config_from_args(args):
    """The run's config, by the one resolver (core/resolve.py): RunConfig defaults < the
    --config file < flags, the task's A.1 warm-up and A.5 schedule where neither sets them.
    A run directory's config.yaml also says how it trained (precision, device): taken unless
    a flag says otherwise."""
    values = {}
    if args.config:
        with open(args.config) as f:
            values, record = split_record(yaml.safe_load(f) or {}, args.config)
        for k in ('precision', 'device'):
            if getattr(args, k) is None and k in record:
                setattr(args, k, str(record[k]))
        if int(record.get('population', 1)) > 1:
            print(f'note: {args.config} trained as one of {record["population"]} members of '
                  'a population; this single run matches it to float rounding, not bit for '
                  'bit', file=sys.stderr)
    return resolve_run(values, flags_given(args), paper_schedule=args.paper_truncation)


def population_from_args(args, cfg):
    """(member configs, run directories): the cartesian product of --seeds and --betas."""
    seeds = args.seeds if args.seeds is not None else [cfg.seed]
    betas = args.betas if args.betas is not None else [cfg.agent.beta]
    if len(seeds) == 0 or len(betas) == 0:
        raise ValueError('a population needs at least one member (K = 0)')
    cfgs = [replace(cfg, seed=s, agent=replace(cfg.agent, beta=b)).validate()
            for b in betas for s in seeds]
    if len(cfgs) == 1:
        c = cfgs[0]
        return cfgs, [Path(args.out or f'runs/{c.task}-{c.agent.algorithm}-s{c.seed}')]
    root = Path(args.out or 'runs')
    tag = '-b{beta:g}' if len(betas) > 1 else ''
    dirs = [root / (f'{c.task}-{c.agent.algorithm}' + tag.format(beta=c.agent.beta)
                    + f'-s{c.seed}') for c in cfgs]
    return cfgs, dirs


def eipo_trainer(args, cfgs, outs):
    """EIPO's runner, refusing or naming what does not apply to it (one line each)."""
    from .onpolicy import EipoTrainer
    if len(cfgs) > 1:
        raise ValueError('eipo trains one run at a time: give one --seeds / --betas value '
                         '(populations stack the TD3 family)')
    if args.replay_from:
        raise ValueError('eipo learns on-policy: --replay-from (off-policy data) does not apply')
    if args.precision != 'fp32' or args.device != 'cpu' or args.impl:
        raise ValueError('eipo has no --precision, --device or --impl choice (fp32 on the CPU)')
    ignored = [f'--{n.replace("_", "-")}' for n in ('truncation_p', 'truncation_p_final',
                                                    'truncation_decay_start',
                                                    'truncation_decay_steps', 'paper_truncation')
               if getattr(args, n) not in (None, False)]
    if ignored:
        print(f'note: eipo has no truncation schedule; {", ".join(ignored)} ignored',
              file=sys.stderr)
    return EipoTrainer(cfgs[0], outs[0], progress=not args.no_progress)


def _train(trainer):
    """Summaries, one per member (EIPO's runner trains one run)."""
    if not isinstance(trainer, PopulationTrainer):
        return [trainer.train()]
    return trainer.train()


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.resume:
        return resume_main(args)
    try:
        replay_check = None
        if args.replay_key_dir:
            if not args.replay_from:
                raise ValueError('--replay-key-dir names the keys of a --replay-from bag; '
                                 'give the bag too')
            # Each row's tag against its actor's key, as the learner node checks the topic's.
            from ..security.auth import bag_tag_check
            replay_check = bag_tag_check(args.replay_key_dir)
        cfg = config_from_args(args)
        args.device = args.device or 'cpu'
        args.precision = args.precision or 'auto'           # issue 31, goal 3
        if args.precision == 'auto':
            args.precision = resolve_precision('auto', args.device,
                                               cfg.agent.algorithm in ON_POLICY, cfg.agent.impl)
            print(f'precision auto: {args.precision} ({cpu_description()}, device '
                  f'{args.device})', flush=True)
        slow = precision_warning(args.precision, args.device)
        if slow:
            print(f'warning: {slow}', file=sys.stderr, flush=True)
        cfgs, outs = population_from_args(args, cfg)
        if cfg.agent.algorithm in ON_POLICY:
            trainer = eipo_trainer(args, cfgs, outs)
        else:
            trainer = PopulationTrainer(
                cfgs, outs, progress=not args.no_progress, precision=args.precision,
                device=args.device, say=lambda m: print(f'[population] {m}', flush=True),
                replay_from=args.replay_from, replay_check=replay_check)
    except (ValueError, TypeError, OSError, MemoryError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    try:
        results = _train(trainer)
    except KeyboardInterrupt:
        print(f'interrupted: checkpoint kept; continue with python -m dexr_ros.train --resume '
              f'{outs[0]}', file=sys.stderr)
        return 130
    except WriteFailed as e:
        return write_failed(e, outs[0])
    report(results, outs)
    return 0


def write_failed(error, out):
    """A full disk (or a lost mount) stops the run cleanly: one line, the last good checkpoint
    kept (files are replaced atomically, the replay before the checkpoint that names it)."""
    print(f'error: {error}; the run stopped, its last checkpoint kept: free space, then '
          f'python -m dexr_ros.train --resume {out}', file=sys.stderr)
    return 1


def resume_main(args):
    try:
        trainer = PopulationTrainer.resume([args.resume], progress=not args.no_progress,
                                           steps=args.steps)
    except (ValueError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    print(f'[resume] {trainer.k} member(s) from step {trainer.t} to {trainer.cfg.steps}',
          flush=True)
    if args.steps is not None and trainer.schedules[0].end < trainer.cfg.steps:
        print(f'note: p keeps the schedule of the first budget (it reaches its floor at step '
              f'{trainer.schedules[0].end}, sooner than in a run given this budget from the '
              'start)', file=sys.stderr)
    try:
        results = trainer.train()
    except KeyboardInterrupt:
        print(f'interrupted again: checkpoint kept; --resume {args.resume} continues',
              file=sys.stderr)
        return 130
    except WriteFailed as e:
        return write_failed(e, args.resume)
    report(results, trainer.out_dirs)
    return 0


def report(results, outs):
    for summary, out in zip(results, outs):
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
