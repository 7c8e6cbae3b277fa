"""MLP actor and twin critic of TD3 (Fujimoto et al. 2018; (256, 256) ReLU, paper A.4.1)."""
import torch
from torch import nn


def mlp(in_dim, hidden, out_dim, layer_norm=False):
    """ReLU MLP; layer_norm: a LayerNorm without gain and bias after the first hidden layer,
    before its ReLU (the actor remedy of issue 46, ActorLossConfig.trunk)."""
    layers, d = [], in_dim
    for i, h in enumerate(hidden):
        layers += [nn.Linear(d, h)]
        if layer_norm and i == 0:
            layers.append(nn.LayerNorm(h, elementwise_affine=False))
        layers.append(nn.ReLU())
        d = h
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Deterministic policy: max_action * tanh(MLP(s))."""

    def __init__(self, obs_dim, act_dim, hidden, max_action, layer_norm=False):
        super().__init__()
        self.net = mlp(obs_dim, hidden, act_dim, layer_norm)
        self.register_buffer('max_action', torch.as_tensor(max_action, dtype=torch.float32))

    def forward(self, obs):
        return self.max_action * torch.tanh(self.net(obs))


class TwinCritic(nn.Module):
    """Clipped double Q-learning: two independent Q(s, a) networks."""

    def __init__(self, obs_dim, act_dim, hidden):
        super().__init__()
        self.q1 = mlp(obs_dim + act_dim, hidden, 1)
        self.q2 = mlp(obs_dim + act_dim, hidden, 1)

    def forward(self, obs, act):
        x = torch.cat([obs, act], dim=-1)
        return self.q1(x).squeeze(-1), self.q2(x).squeeze(-1)

    def q1_only(self, obs, act):
        return self.q1(torch.cat([obs, act], dim=-1)).squeeze(-1)
