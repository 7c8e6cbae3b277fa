"""Disagreement (Pathak et al. 2019): b = variance across an ensemble of forward models."""
import torch
from torch import nn

from .base import IntrinsicModel


class EnsembleLinear(nn.Module):
    """K independent linear layers applied in one batched matmul: x [K, N, in] -> [K, N, out]."""

    def __init__(self, k, in_dim, out_dim):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(k, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(k, 1, out_dim))
        bound = 1.0 / in_dim ** 0.5  # nn.Linear's default init, per member
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x):
        return torch.baddbmm(self.bias, x, self.weight)


class Disagreement(IntrinsicModel):
    """K forward models of s' - s, each from its own initialisation, trained on the same batch.

    The reward is the variance of their predictions, averaged over state dimensions: high where
    the models have not been trained to agree, and (unlike prediction error) not inflated by
    irreducible noise in the dynamics.
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__(cfg)
        k, dims = cfg.ensemble_size, [obs_dim + act_dim, *cfg.hidden, obs_dim]
        layers = []
        for i, (d_in, d_out) in enumerate(zip(dims[:-1], dims[1:])):
            layers.append(EnsembleLinear(k, d_in, d_out))
            if i < len(dims) - 2:
                layers.append(nn.ReLU())
        self.ensemble = nn.Sequential(*layers)
        self.k = k
        self._make_optimizer()

    def _predictions(self, obs, action):
        x = torch.cat([obs, action], dim=-1)
        return self.ensemble(x.unsqueeze(0).expand(self.k, -1, -1))   # [K, N, obs_dim]

    def loss(self, obs, action, next_obs):
        pred = self._predictions(obs, action)
        return (pred - (next_obs - obs).unsqueeze(0)).pow(2).mean(dim=(1, 2)).sum()

    @torch.no_grad()
    def reward(self, obs, action, next_obs):
        return self._predictions(obs, action).var(dim=0).mean(dim=-1)
