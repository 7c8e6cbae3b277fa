"""Dynamics prediction error (Stadie et al. 2015): b = || f(s, a) - s' ||^2 / dim."""
import torch

from ..networks import mlp
from .base import IntrinsicModel


class Dynamics(IntrinsicModel):
    """A forward model of the state change; its squared error is the novelty reward.

    Stadie et al. predict in an autoencoder's feature space for pixels; on low-dimensional
    MuJoCo states the state itself serves (predicting s' - s, which is the learnable part).
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__(cfg)
        self.forward_model = mlp(obs_dim + act_dim, cfg.hidden, obs_dim)
        self._make_optimizer()

    def _error(self, obs, action, next_obs):
        pred = self.forward_model(torch.cat([obs, action], dim=-1))
        return (pred - (next_obs - obs)).pow(2).mean(dim=-1)

    def loss(self, obs, action, next_obs):
        return self._error(obs, action, next_obs).mean()

    @torch.no_grad()
    def reward(self, obs, action, next_obs):
        return self._error(obs, action, next_obs)
