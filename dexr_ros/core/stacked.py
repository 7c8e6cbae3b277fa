"""K independent MLPs evaluated as one: each layer a batched matmul over stacked weights.

Used by the fast learner (the four critics of dexr as one ensemble of four, the two actors as
one of two) and by the Disagreement ensemble. Layer k of member m is exactly nn.Linear's
x @ W.T + b with W = weight[m].T, so members import from and export to the reference modules.
"""
import torch
from torch import nn


class StackedLinear(nn.Module):
    """K independent linear layers: x [K, N, in] -> [K, N, out] in one baddbmm."""

    def __init__(self, k, in_dim, out_dim):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(k, in_dim, out_dim))
        self.bias = nn.Parameter(torch.empty(k, 1, out_dim))
        bound = 1.0 / in_dim ** 0.5  # nn.Linear's default init, per member
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x, members=None):
        if members is None:
            return torch.baddbmm(self.bias, x, self.weight)
        return torch.baddbmm(self.bias[members], x, self.weight[members])


class StackedMLP(nn.Module):
    """K MLPs of the same shape with ReLU between layers (networks.mlp, stacked)."""

    def __init__(self, k, in_dim, hidden, out_dim):
        super().__init__()
        dims = [in_dim, *hidden, out_dim]
        self.layers = nn.ModuleList(StackedLinear(k, a, b) for a, b in zip(dims[:-1], dims[1:]))
        self.k = k

    def forward(self, x, members=None):
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            x = layer(x, members)
            if i < last:
                x = torch.relu(x)
        return x

    @torch.no_grad()
    def load_members(self, mlps):
        """Copy K reference MLPs (nn.Sequential from networks.mlp) into the stack."""
        assert len(mlps) == self.k
        for m, seq in enumerate(mlps):
            linears = [mod for mod in seq if isinstance(mod, nn.Linear)]
            for layer, lin in zip(self.layers, linears):
                layer.weight[m].copy_(lin.weight.T)
                layer.bias[m, 0].copy_(lin.bias)

    @torch.no_grad()
    def export_member(self, m, seq):
        """Copy member m into a reference MLP (nn.Sequential from networks.mlp), in place."""
        linears = [mod for mod in seq if isinstance(mod, nn.Linear)]
        for layer, lin in zip(self.layers, linears):
            lin.weight.copy_(layer.weight[m].T)
            lin.bias.copy_(layer.bias[m, 0])
