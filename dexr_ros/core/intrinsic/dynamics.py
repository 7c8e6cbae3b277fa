"""Dynamics prediction error (Stadie et al. 2015): b = || f(s, a) - s' ||^2 / dim."""
import torch

from ..stacked import StackedMLP
from .base import IntrinsicModel


class Dynamics(IntrinsicModel):
    """A forward model of the next state (cfg.target: or of the state change); its squared
    error is the novelty reward.

    Stadie et al. predict the next state's encoding (an autoencoder's, for pixels); on
    low-dimensional MuJoCo states the state itself serves.
    """

    def __init__(self, obs_dim, act_dim, cfg, members=1, generators=None, precision='fp32'):
        super().__init__(cfg, members)
        self.forward_model = StackedMLP(self.members, obs_dim + act_dim, cfg.hidden, obs_dim)
        self.prepare(generators, precision)

    def stacks(self):
        return {'forward_model': self.forward_model}

    def _error(self, obs, action, next_obs):
        pred = self.net('forward_model')(torch.cat([obs, action], dim=-1))
        return (pred - self.target(obs, next_obs)).pow(2).mean(dim=-1)    # [P, N]

    def member_losses(self, obs, action, next_obs):
        return self._error(obs, action, next_obs).mean(dim=1)

    def member_rewards(self, obs, action, next_obs):
        return self._error(obs, action, next_obs)
