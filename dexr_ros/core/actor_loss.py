"""TD3's actor loss, and the remedies for a tanh actor that saturates (issue 46).

TD3 (A.1) moves each actor up its critic's Q1: loss = -mean_B Q1(s, max * tanh(u(s))). Under a
bonus that dominates the reward, u grows past tanh's knee and tanh's slope there (~0) stops
every gradient (docs/maze-diagnosis.md). The remedies (ActorLossConfig), each off by default:
- a penalty lambda * mean_B sum_j u_j^2 on the pre-tanh outputs (rlkit's
  policy_pre_activation_weight);
- the Q term divided by its detached batch mean |Q| (TD3+BC's lambda, Fujimoto & Gu 2021);
  on its own Adam nearly undoes it (a loss times a slowly varying constant), with the penalty
  it makes lambda mean the same at any beta;
- inverting gradients (Hausknecht & Stone 2016) in tanh's place on the backward pass.
One function serves the reference learner ([B] per actor) and the stacked ones ([S, B] over S
actor slots), eager and inside impl compiled's graphs, so all three compute one loss.
"""
import torch


class InvertingTanh(torch.autograd.Function):
    """Forward max * tanh(u); backward dL/du = dL/da * max * (room to the bound that the step
    moves a towards) / (2 max): Hausknecht & Stone's factor (p_max - p) / (p_max - p_min) when
    the gradient would raise a, (p - p_min) / (p_max - p_min) when it would lower it, applied
    straight through tanh, whose slope at a saturated unit would zero it as well."""

    @staticmethod
    def forward(u, max_action):
        return max_action * torch.tanh(u)

    @staticmethod
    def setup_context(ctx, inputs, output):
        ctx.save_for_backward(output, inputs[1])

    @staticmethod
    def backward(ctx, grad):
        a, max_action = ctx.saved_tensors
        # Gradient descent moves a by -grad: up when grad < 0.
        room = torch.where(grad < 0, max_action - a, a + max_action) / 2.0
        return grad * room, None


def actions(u, max_action, cfg, on=None):
    """The actions max * tanh(u) of pre-tanh outputs u [..., B, act]; with inverting gradients
    (on: [...] bool, which slots) their backward pass is InvertingTanh's."""
    a = max_action * torch.tanh(u)
    if cfg.bounds == 'tanh':
        return a
    inverted = InvertingTanh.apply(u, max_action)
    return inverted if on is None else torch.where(on[..., None, None], inverted, a)


def actor_losses(q1, u, cfg, on=None):
    """Each actor's loss [...] from its Q1 at its own actions, q1 [..., B], and its pre-tanh
    outputs u [..., B, act]. on: [...] bool, the slots the remedies apply to (None: every
    one). With every remedy off it is -mean_B Q1, the same operations as TD3's."""
    q_term = q1.mean(dim=-1)
    if cfg.q_term == 'normalised':
        scale = q1.detach().abs().mean(dim=-1).clamp_min(1e-8)
        q_term = q_term / (scale if on is None else torch.where(on, scale, 1.0))
    loss = -q_term
    if cfg.preact_penalty > 0.0:
        penalty = u.float().pow(2).sum(dim=-1).mean(dim=-1)
        weight = cfg.preact_penalty if on is None else cfg.preact_penalty * on.float()
        loss = loss + weight * penalty
    return loss


def actor_slots(names, members, on):
    """[members * n] bools, on(name) for each stacked actor slot in the member-major order
    PopulationLearner lays them out in: the one layout of the remedies' and the trunk's masks."""
    return [bool(on(name)) for _ in range(members) for name in names]


def remedy_slots(names, members, cfg, device=None):
    """[members * n] bool tensor: which stacked actor slots get the remedies; None where every
    slot does."""
    if cfg.agents == 'all':
        return None
    return torch.tensor(actor_slots(names, members, cfg.applies_to), device=device)
