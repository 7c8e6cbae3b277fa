"""What every intrinsic reward model offers: a reward for a batch and a training step on one.

Every model is population-native: its networks are stacks with one slot per member of a
population (P = 1 for a single run), inputs are [P, N, dim] and rewards [P, N]; a 2-D input
[N, dim] is a single run's batch. Each member's loss is its own mean, and the losses are
summed, so each member's gradients (and Adam steps) are exactly those of a run on its own.
"""
import torch

from ..optim import adam
from ..stacked import LowPrecisionCopy, stacked_forward


class IntrinsicModel(torch.nn.Module):
    """b(s, a, s'): rewards and training loss. No normalisation: beta alone scales it (Eq. 7)."""

    #: stack slots per population member (the Disagreement ensemble has several)
    slots_per_member = 1

    def __init__(self, cfg, members=1):
        super().__init__()
        self.cfg = cfg
        self.members = int(members)
        self.optimizer = None  # built by subclasses once their parameters exist
        self.low = None        # name -> LowPrecisionCopy, with precision bf16
        self.cast = None       # or a dtype the weights are cast to where used (impl compiled)

    def stacks(self):
        """name -> StackedMLP, in the order their members are initialised."""
        raise NotImplementedError

    def prepare(self, generators=None, precision='fp32'):
        """Per-member init (each member from its own stream), optimizer, precision."""
        if generators is not None:
            s = self.slots_per_member
            for m, g in enumerate(generators):
                for stack in self.stacks().values():
                    stack.reset_members(range(m * s, (m + 1) * s), g)
        self.optimizer = adam(self.parameters(), self.cfg.lr)
        if precision == 'bf16':
            self.low = {name: LowPrecisionCopy(st) for name, st in self.stacks().items()}

    def net(self, name):
        """The stack to run: its bf16 copy under --precision bf16, the stack cast where used
        (cast_inside), else the stack itself."""
        if self.low is not None:
            return self.low[name]
        stack = self.stacks()[name]
        if self.cast is None:
            return stack
        # The weights read at each call: under torch.func.functional_call they are the
        # substituted ones.
        return lambda x: stacked_forward(
            stack, [p for layer in stack.layers for p in (layer.weight, layer.bias)], x,
            dtype=self.cast)

    def cast_inside(self, dtype):
        """Run the matmuls in dtype by casting the fp32 weights where they are used, instead
        of keeping bf16 copies (impl compiled: the casts are inside its graphs)."""
        self.low, self.cast = None, dtype

    def target(self, obs, next_obs):
        """What a forward model predicts (cfg.target): s', or s' - s."""
        return next_obs if self.cfg.target == 'next_obs' else next_obs - obs

    def forward(self, obs, action, next_obs, rewards=False):
        """[P] member losses of [P, N, dim] inputs, or with rewards [P, N] member rewards (for
        torch.func.functional_call)."""
        if rewards:
            return self.member_rewards(obs, action, next_obs)
        return self.member_losses(obs, action, next_obs)

    def member_losses(self, obs, action, next_obs):
        """[P] losses, each member's own mean over its batch."""
        raise NotImplementedError

    def member_rewards(self, obs, action, next_obs):
        """[P, N] rewards of [P, N, dim] inputs."""
        raise NotImplementedError

    def loss(self, obs, action, next_obs):
        if obs.dim() == 2:
            obs, action, next_obs = obs[None], action[None], next_obs[None]
        return self.member_losses(obs, action, next_obs).sum()

    @torch.no_grad()
    def reward(self, obs, action, next_obs):
        if obs.dim() == 2:
            return self.member_rewards(obs[None], action[None], next_obs[None])[0]
        return self.member_rewards(obs, action, next_obs)

    def update(self, obs, action, next_obs):
        """One Adam step on the model loss (the paper's line 19 of Algorithm 1)."""
        single = obs.dim() == 2
        if single:
            obs, action, next_obs = obs[None], action[None], next_obs[None]
        losses = self.member_losses(obs, action, next_obs)
        self.optimizer.zero_grad(set_to_none=True)
        losses.sum().backward()
        if self.low is not None:
            for copy in self.low.values():
                copy.push_grads()
        self.optimizer.step()
        if self.low is not None:
            for copy in self.low.values():
                copy.refresh()
        losses = losses.detach()
        return {'intrinsic_loss': losses[0] if single else losses}
