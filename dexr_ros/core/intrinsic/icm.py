"""Intrinsic Curiosity Module (Pathak et al. 2017): forward error in a learned feature space."""
import torch

from ..networks import mlp
from .base import IntrinsicModel


class ICM(IntrinsicModel):
    """Features phi(s) learned by an inverse model (predict a from phi(s), phi(s')); a forward
    model predicts phi(s') from (phi(s), a); b = 0.5 * || f(phi(s), a) - phi(s') ||^2.

    The inverse loss is a squared error (continuous actions). The forward loss does not move
    phi(s') toward the prediction (it is detached), so the features cannot collapse to make the
    forward task trivial; they are shaped by the inverse model, as in the paper.
    """

    def __init__(self, obs_dim, act_dim, cfg):
        super().__init__(cfg)
        f = cfg.feature_dim
        self.encoder = mlp(obs_dim, cfg.hidden, f)
        self.inverse_model = mlp(2 * f, cfg.hidden, act_dim)
        self.forward_model = mlp(f + act_dim, cfg.hidden, f)
        self._make_optimizer()

    def _terms(self, obs, action, next_obs):
        phi, phi_next = self.encoder(obs), self.encoder(next_obs)
        pred_action = self.inverse_model(torch.cat([phi, phi_next], dim=-1))
        pred_next = self.forward_model(torch.cat([phi, action], dim=-1))
        forward_err = 0.5 * (pred_next - phi_next.detach()).pow(2).sum(dim=-1)
        inverse_err = (pred_action - action).pow(2).mean(dim=-1)
        return forward_err, inverse_err

    def loss(self, obs, action, next_obs):
        forward_err, inverse_err = self._terms(obs, action, next_obs)
        w = self.cfg.icm_forward_weight
        return (1.0 - w) * inverse_err.mean() + w * forward_err.mean()

    @torch.no_grad()
    def reward(self, obs, action, next_obs):
        return self._terms(obs, action, next_obs)[0]
