"""Checkpoints of the in-process runner and what continues from them: each member's exact
state at an evaluation (or Ctrl-C), a population resumed from its members' checkpoints, a run
taken on to a larger budget, and a run the ROS graph trained continued in-process. Every
checkpoint is read through records/checkpoints.load_checkpoint (one reader, every format)."""
from pathlib import Path

import numpy as np
import torch
import yaml

from ..core.config import ON_POLICY, RunConfig, from_dict, replace, to_dict
from ..core.replay import replay_capacity
from ..core.tasks import env_state, set_env_state
from ..records.checkpoints import load_checkpoint
from ..records.runio import load_arrays


def _run_record(out_dir):
    try:
        return yaml.safe_load((Path(out_dir) / 'config.yaml').read_text()) or {}
    except OSError:
        return {}


def _trained_device(ckpt, out_dir):
    if 'device' in ckpt:
        return str(ckpt['device'])
    return str(_run_record(out_dir).get('device', 'cpu'))

def population_checkpoints(out_dirs):
    """(run directories, their checkpoints) of a population to resume: one member's directory
    names its whole population; every member must have a checkpoint with resume state."""
    def read(d):
        path = Path(d) / 'checkpoint.pt'
        if not path.is_file():
            raise ValueError(f'nothing to resume in {d}: it has no checkpoint.pt')
        ckpt = load_checkpoint(path)
        if 'resume' not in ckpt and ckpt['trainer'] != 'graph':
            raise ValueError(f'{d}: its checkpoint has no resume state (the reference '
                             'learner, or an env that cannot be snapshot mid-episode: '
                             'only MuJoCo tasks can)')
        return ckpt
    ckpts = [read(d) for d in out_dirs]
    if ckpts[0]['trainer'] == 'graph':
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


class Checkpoints:
    """PopulationTrainer's checkpoints and resumes (runners/population.py trains)."""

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
            own = {}
            if resumable:
                run.flush()
                own['resume'] = self._resume_state(k, t, run, envs[k])
                run.save_arrays('replay.npz', self.buffer.member_state_dict(k))
            run.save_checkpoint('in_process', config=to_dict(cfg),
                                learner=self.learner.member_state_dict(k), env_steps=t,
                                episodes=self.episodes[k],
                                schedule=self.schedules[k].state_dict(),
                                precision=self.precision, device=self.device, **own)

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
        if ckpts[0]['trainer'] == 'graph':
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
