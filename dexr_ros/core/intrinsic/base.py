"""What every intrinsic reward model offers: a reward for a batch and a training step on one."""
import torch


class IntrinsicModel(torch.nn.Module):
    """b(s, a, s'): rewards and training loss. No normalisation: beta alone scales it (Eq. 7)."""

    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.optimizer = None  # built by subclasses once their parameters exist

    def _make_optimizer(self):
        try:  # one fused kernel per step instead of a handful of foreach ops
            self.optimizer = torch.optim.Adam(self.parameters(), lr=self.cfg.lr, fused=True)
        except (RuntimeError, TypeError):
            self.optimizer = torch.optim.Adam(self.parameters(), lr=self.cfg.lr)

    def loss(self, obs, action, next_obs):
        raise NotImplementedError

    def reward(self, obs, action, next_obs):
        raise NotImplementedError

    def update(self, obs, action, next_obs):
        """One Adam step on the model loss (the paper's line 19 of Algorithm 1)."""
        loss = self.loss(obs, action, next_obs)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        return {'intrinsic_loss': loss.detach()}
