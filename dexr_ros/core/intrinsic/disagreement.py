"""Disagreement (Pathak et al. 2019): b = variance across an ensemble of forward models."""
import torch

from ..stacked import StackedMLP
from .base import IntrinsicModel


class Disagreement(IntrinsicModel):
    """K forward models of s' (cfg.target: or of s' - s), each from its own initialisation,
    trained on the same batch.

    The reward is the variance of their predictions, averaged over state dimensions: high where
    the models have not been trained to agree, and (unlike prediction error) not inflated by
    irreducible noise in the dynamics. Predicting s' (as the official code and URLB do) the
    models must carry the position through, which they agree on only where they were trained:
    the reward marks novel places. Predicting s' - s, the change is the same wherever the
    dynamics are (a point mass in open space), so only contacts stay uncertain.
    """

    def __init__(self, obs_dim, act_dim, cfg, members=1, generators=None, precision='fp32'):
        super().__init__(cfg, members)
        self.k = self.slots_per_member = cfg.ensemble_size
        self.ensemble = StackedMLP(self.members * self.k, obs_dim + act_dim, cfg.hidden, obs_dim)
        self.prepare(generators, precision)

    def stacks(self):
        return {'ensemble': self.ensemble}

    def _predictions(self, obs, action):
        p, n = obs.shape[:2]
        x = torch.cat([obs, action], dim=-1)
        x = x.unsqueeze(1).expand(p, self.k, n, x.shape[-1]).reshape(p * self.k, n, -1)
        return self.net('ensemble')(x).view(p, self.k, n, -1)     # [P, K, N, obs_dim]

    def member_losses(self, obs, action, next_obs):
        pred = self._predictions(obs, action)
        err = (pred - self.target(obs, next_obs).unsqueeze(1)).pow(2).mean(dim=(2, 3))  # [P, K]
        return err.sum(dim=1)

    def member_rewards(self, obs, action, next_obs):
        pred = self._predictions(obs, action)
        # Unbiased variance over members, written out: torch.var over a size-K dim takes a
        # slow reduction path on CPU (~0.4 ms for K=5, batch 256).
        dev = pred - pred.mean(dim=1, keepdim=True)
        return dev.pow(2).sum(dim=1).mean(dim=-1) / (self.k - 1)
