"""Disagreement (Pathak et al. 2019): b = variance across an ensemble of forward models."""
import torch

from ..stacked import StackedMLP
from .base import IntrinsicModel


class Disagreement(IntrinsicModel):
    """K forward models of s' - s, each from its own initialisation, trained on the same batch.

    The reward is the variance of their predictions, averaged over state dimensions: high where
    the models have not been trained to agree, and (unlike prediction error) not inflated by
    irreducible noise in the dynamics.
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__(cfg)
        self.k = cfg.ensemble_size
        self.ensemble = StackedMLP(self.k, obs_dim + act_dim, cfg.hidden, obs_dim)
        self._make_optimizer()

    def _predictions(self, obs, action):
        x = torch.cat([obs, action], dim=-1)
        return self.ensemble(x.unsqueeze(0).expand(self.k, -1, -1))   # [K, N, obs_dim]

    def loss(self, obs, action, next_obs):
        pred = self._predictions(obs, action)
        return (pred - (next_obs - obs).unsqueeze(0)).pow(2).mean(dim=(1, 2)).sum()

    @torch.no_grad()
    def reward(self, obs, action, next_obs):
        pred = self._predictions(obs, action)
        # Unbiased variance over members, written out: torch.var over a size-K leading dim
        # takes a slow reduction path on CPU (~0.4 ms for K=5, batch 256).
        dev = pred - pred.mean(dim=0, keepdim=True)
        return dev.pow(2).sum(dim=0).mean(dim=-1) / (self.k - 1)
