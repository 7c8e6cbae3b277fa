"""The core's parameter steps: its one Adam, fused (one kernel per step) where torch has it,
the same step as arithmetic for impl compiled's graphs, and TD3's soft update."""
import torch


def adam(params, lr):
    try:
        opt = torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):  # a torch without fused Adam for these tensors
        opt = torch.optim.Adam(params, lr=lr, foreach=True)
    # Its step stays out of impl compiled's graphs: it is one kernel already, and traced
    # it would be compiled again for every optimizer a process makes (past torch's
    # recompile limit, a grid worker's later jobs would run uncompiled). impl compiled
    # does the same arithmetic in its graphs instead (adam_step_), on this optimizer's state.
    opt.step = torch.compiler.disable(opt.step)
    return opt


def adam_inputs(opt):
    """What adam_step_ needs of an Adam for one step, after the gradients: (parameters, first
    moments, second moments, this step's factors, beta1, beta2, eps), read at each step (a
    loaded state_dict brings its own). The step count advances here. State is made as torch's
    fused Adam makes it at its first step, so the optimizer's state_dict (checkpoints, resume,
    either impl) is the same whichever path stepped it."""
    group = opt.param_groups[0]
    if group['weight_decay'] or group['amsgrad'] or group['maximize']:
        raise ValueError('adam_step_ implements plain Adam only')
    states = []
    for p in group['params']:
        st = opt.state[p]
        if not st:
            st['step'] = torch.zeros((), dtype=torch.float32, device=p.device)
            st['exp_avg'] = torch.zeros_like(p, memory_format=torch.preserve_format)
            st['exp_avg_sq'] = torch.zeros_like(p, memory_format=torch.preserve_format)
        states.append(st)
    steps = [st['step'] for st in states]
    torch._foreach_add_(steps, 1)
    step = float(steps[0])        # every parameter of a group steps together
    beta1, beta2 = group['betas']
    # Computed here, not in the graph: inductor inlines scalar arithmetic into the elementwise
    # kernel that uses it, and recomputed the two powers for every 8 values (6x slower).
    factors = torch.tensor([group['lr'] / (1 - beta1 ** step), (1 - beta2 ** step) ** 0.5],
                           device=steps[0].device)
    return ([p.detach() for p in group['params']], [st['exp_avg'] for st in states],
            [st['exp_avg_sq'] for st in states], factors, beta1, beta2, group['eps'])


def adam_step_(grads, params, exp_avgs, exp_avg_sqs, factors, beta1, beta2, eps):
    """torch.optim.Adam's step (A.4's optimizer; its single-tensor formula, up to the order of
    a rounding or two against the fused kernel), in place, to be traced into a compiled
    graph: adam_step_(grads, *adam_inputs(opt))."""
    step_size, bias_correction2_sqrt = factors[0], factors[1]
    for p, g, m, v in zip(params, grads, exp_avgs, exp_avg_sqs):
        m.lerp_(g, 1 - beta1)
        v.mul_(beta2).addcmul_(g, g, value=1 - beta2)
        p.sub_(step_size * m / (v.sqrt() / bias_correction2_sqrt + eps))


def polyak_(critic_target, critic, actor_target, actor, tau):
    """The targets' tensors toward the networks' by tau, in place (TD3's soft update); impl
    fast calls it on the modules' parameters, impl compiled inside its graph."""
    torch._foreach_lerp_(critic_target, critic, tau)
    torch._foreach_lerp_(actor_target, actor, tau)
