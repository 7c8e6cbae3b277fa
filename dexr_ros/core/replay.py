"""One replay buffer shared by both agents; each transition records which policy acted."""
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


class ReplayBuffer:
    """Fixed-capacity ring buffer of numpy arrays, sampled uniformly."""

    def __init__(self, obs_dim, act_dim, capacity=1_000_000, seed=0):
        self.capacity = int(capacity)
        self.obs = np.zeros((self.capacity, obs_dim), np.float32)
        self.action = np.zeros((self.capacity, act_dim), np.float32)
        self.reward = np.zeros(self.capacity, np.float32)
        self.next_obs = np.zeros((self.capacity, obs_dim), np.float32)
        self.not_done = np.zeros(self.capacity, np.float32)
        self.phase = np.zeros(self.capacity, np.uint8)
        self.size = 0
        self.ptr = 0
        self.rng = np.random.default_rng(seed)

    def __len__(self):
        return self.size

    def add(self, obs, action, reward, next_obs, terminated, phase):
        i = self.ptr
        self.obs[i] = obs
        self.action[i] = action
        self.reward[i] = reward
        self.next_obs[i] = next_obs
        self.not_done[i] = 0.0 if terminated else 1.0
        self.phase[i] = phase
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size):
        if self.size == 0:
            raise ValueError('cannot sample from an empty replay buffer')
        idx = self.rng.integers(0, self.size, size=batch_size)
        return Batch(torch.from_numpy(self.obs[idx]), torch.from_numpy(self.action[idx]),
                     torch.from_numpy(self.reward[idx]), torch.from_numpy(self.next_obs[idx]),
                     torch.from_numpy(self.not_done[idx]),
                     torch.from_numpy(self.phase[idx].astype(np.int64)))

    def phase_counts(self):
        p = self.phase[:self.size]
        return {'ext': int((p == PHASE_EXT).sum()), 'int': int((p == PHASE_INT).sum())}

    def state_dict(self):
        n = self.size
        return {'obs': self.obs[:n].copy(), 'action': self.action[:n].copy(),
                'reward': self.reward[:n].copy(), 'next_obs': self.next_obs[:n].copy(),
                'not_done': self.not_done[:n].copy(), 'phase': self.phase[:n].copy(),
                'ptr': self.ptr}
