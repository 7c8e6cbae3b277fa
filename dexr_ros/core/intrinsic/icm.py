"""Intrinsic Curiosity Module (Pathak et al. 2017): forward error in a learned feature space."""
import torch

from ..stacked import StackedMLP
from .base import IntrinsicModel


class ICM(IntrinsicModel):
    """Features phi(s) learned by an inverse model (predict a from phi(s), phi(s')); a forward
    model predicts phi(s') from (phi(s), a); b = 0.5 * || f(phi(s), a) - phi(s') ||^2.

    The inverse loss is a squared error (continuous actions). The forward loss does not move
    phi(s') toward the prediction (it is detached), so the features cannot collapse to make the
    forward task trivial; they are shaped by the inverse model, as in the paper.
    """

    def __init__(self, obs_dim, act_dim, cfg, members=1, generators=None, precision='fp32'):
        super().__init__(cfg, members)
        f, p = cfg.feature_dim, self.members
        self.encoder = StackedMLP(p, obs_dim, cfg.hidden, f)
        self.inverse_model = StackedMLP(p, 2 * f, cfg.hidden, act_dim)
        self.forward_model = StackedMLP(p, f + act_dim, cfg.hidden, f)
        self.prepare(generators, precision)

    def stacks(self):
        return {'encoder': self.encoder, 'inverse_model': self.inverse_model,
                'forward_model': self.forward_model}

    def _terms(self, obs, action, next_obs):
        enc = self.net('encoder')
        phi, phi_next = enc(obs), enc(next_obs)
        pred_action = self.net('inverse_model')(torch.cat([phi, phi_next], dim=-1))
        pred_next = self.net('forward_model')(torch.cat([phi, action], dim=-1))
        forward_err = 0.5 * (pred_next - phi_next.detach()).pow(2).sum(dim=-1)   # [P, N]
        inverse_err = (pred_action - action).pow(2).mean(dim=-1)
        return forward_err, inverse_err

    def member_losses(self, obs, action, next_obs):
        forward_err, inverse_err = self._terms(obs, action, next_obs)
        w = self.cfg.icm_forward_weight
        return (1.0 - w) * inverse_err.mean(dim=1) + w * forward_err.mean(dim=1)

    def member_rewards(self, obs, action, next_obs):
        return self._terms(obs, action, next_obs)[0]
