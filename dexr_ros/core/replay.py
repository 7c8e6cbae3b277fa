"""One replay buffer shared by both agents; each transition records which policy acted.

PopulationReplay holds K members' buffers as [K, capacity, dim] float32 arrays (members step
in lockstep, so they share one write pointer); member k samples with its own generator.
ReplayBuffer is a population of one with [B, ...] batches.
"""
from typing import NamedTuple

import numpy as np
import torch

PHASE_EXT, PHASE_INT = 0, 1


class Batch(NamedTuple):
    obs: torch.Tensor
    action: torch.Tensor
    reward: torch.Tensor
    next_obs: torch.Tensor
    not_done: torch.Tensor     # 1 - terminated: time-limit truncation still bootstraps
    phase: torch.Tensor

    def head(self, n):
        """The first n samples (the intrinsic model trains on 25% of each batch, A.1)."""
        return Batch(*(x[:n] for x in self))

REPLAY_CAPACITY = 1_000_000     # TD3's own buffer size (Fujimoto et al. 2018)


def replay_capacity(steps):
    """A run's buffer: its whole budget, up to REPLAY_CAPACITY (0 steps: no budget, the cap)."""
    return max(1, min(int(steps), REPLAY_CAPACITY)) if steps else REPLAY_CAPACITY


def buffer_bytes(members, obs_dim, act_dim, capacity):
    """Bytes of a PopulationReplay: obs, next_obs, action, reward, not_done (float32) and the
    phase byte per transition."""
    return int(members) * int(capacity) * ((2 * obs_dim + act_dim + 2) * 4 + 1)


class PopulationReplay:
    """K fixed-capacity ring buffers of numpy arrays, each sampled uniformly by its member."""

    def __init__(self, members, obs_dim, act_dim, capacity, rngs):
        if len(rngs) != members:
            raise ValueError(f'{len(rngs)} samplers for {members} members')
        self.members, self.capacity = int(members), int(capacity)
        k, c = self.members, self.capacity
        # np.zeros maps zero pages lazily: memory is only taken as the buffers fill.
        self.obs = np.zeros((k, c, obs_dim), np.float32)
        self.action = np.zeros((k, c, act_dim), np.float32)
        self.reward = np.zeros((k, c), np.float32)
        self.next_obs = np.zeros((k, c, obs_dim), np.float32)
        self.not_done = np.zeros((k, c), np.float32)
        self.phase = np.zeros((k, c), np.uint8)
        self.size = 0
        self.ptr = 0
        self.rngs = list(rngs)
        self._rows = np.arange(k)[:, None]

    def __len__(self):
        return self.size

    def add(self, obs, action, reward, next_obs, terminated, phase):
        """One transition per member: [K, ...] arrays (or sequences) in member order."""
        i = self.ptr
        self.obs[:, i] = obs
        self.action[:, i] = action
        self.reward[:, i] = reward
        self.next_obs[:, i] = next_obs
        self.not_done[:, i] = 1.0 - np.asarray(terminated, np.float32)
        self.phase[:, i] = phase
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size, device=None):
        """[K, B, ...] tensors; member k's indices from member k's generator."""
        if self.size == 0:
            raise ValueError('cannot sample from an empty replay buffer')
        idx = np.stack([rng.integers(0, self.size, size=batch_size) for rng in self.rngs])
        r = self._rows
        batch = Batch(torch.from_numpy(self.obs[r, idx]), torch.from_numpy(self.action[r, idx]),
                      torch.from_numpy(self.reward[r, idx]),
                      torch.from_numpy(self.next_obs[r, idx]),
                      torch.from_numpy(self.not_done[r, idx]),
                      torch.from_numpy(self.phase[r, idx].astype(np.int64)))
        if device is not None and torch.device(device).type != 'cpu':
            batch = Batch(*(x.to(device, non_blocking=True) for x in batch))
        return batch

    def phase_counts(self, k=0):
        p = self.phase[k, :self.size]
        return {'ext': int((p == PHASE_EXT).sum()), 'int': int((p == PHASE_INT).sum())}

    def load_member_states(self, states, ptr=None):
        """Refill every member from its member_state_dict() (a resumed population): the same
        arrays and, unless `ptr` says otherwise, the same write position."""
        sizes = {len(s['reward']) for s in states}
        if len(states) != self.members or len(sizes) != 1:
            raise ValueError(f'{len(states)} saved members of sizes {sorted(sizes)} do not fill '
                             f'a population of {self.members} stepping together')
        n = sizes.pop()
        if n > self.capacity:
            raise ValueError(f'{n} saved transitions do not fit a buffer of {self.capacity}')
        for k, state in enumerate(states):
            for name in ('obs', 'action', 'reward', 'next_obs', 'not_done', 'phase'):
                getattr(self, name)[k, :n] = state[name]
        self.size = n
        if ptr is None:
            ptr = int(states[0]['ptr'])
            if ptr == 0 and n < self.capacity:
                # A smaller buffer that filled exactly wrapped to 0 (a run continued to a
                # larger budget, by another trainer too): go on after what it holds.
                ptr = n
        self.ptr = int(ptr) % self.capacity

    def sampler_state(self, k):
        return self.rngs[k].bit_generator.state

    def load_sampler_state(self, k, state):
        self.rngs[k].bit_generator.state = state

    def member_state_dict(self, k):
        """Member k's stored transitions, as views (no copy: a 1M-transition Humanoid buffer
        is 2.9 GB), for saving at once."""
        n = self.size
        return {'obs': self.obs[k, :n], 'action': self.action[k, :n],
                'reward': self.reward[k, :n], 'next_obs': self.next_obs[k, :n],
                'not_done': self.not_done[k, :n], 'phase': self.phase[k, :n], 'ptr': self.ptr}


class ReplayBuffer:
    """One run's buffer (the learner node's): a population of one, with [N, ...] views of its
    arrays and [B, ...] batches."""

    def __init__(self, obs_dim, act_dim, capacity=REPLAY_CAPACITY, seed=0, rng=None):
        self.pop = PopulationReplay(1, obs_dim, act_dim, capacity,
                                    [rng if rng is not None else np.random.default_rng(seed)])
        self.capacity = self.pop.capacity
        for name in ('obs', 'action', 'reward', 'next_obs', 'not_done', 'phase'):
            setattr(self, name, getattr(self.pop, name)[0])     # views, no copies

    @property
    def size(self):
        return self.pop.size

    @property
    def ptr(self):
        return self.pop.ptr

    @property
    def rng(self):
        return self.pop.rngs[0]

    def __len__(self):
        return self.pop.size

    def add(self, obs, action, reward, next_obs, terminated, phase):
        self.pop.add(obs, action, reward, next_obs, [terminated], phase)

    def sample(self, batch_size, device=None):
        return Batch(*(x[0] for x in self.pop.sample(batch_size, device)))

    def phase_counts(self):
        return self.pop.phase_counts(0)

    def state_dict(self):
        return self.pop.member_state_dict(0)

    def load_state_dict(self, state):
        """Refill from state_dict() (a resumed learner): same arrays, same write position."""
        self.pop.load_member_states([state])
