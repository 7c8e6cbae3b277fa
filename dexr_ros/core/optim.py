"""The one Adam of the core: fused (one kernel per step) where torch has it."""
import torch


def adam(params, lr):
    try:
        opt = torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):  # a torch without fused Adam for these tensors
        opt = torch.optim.Adam(params, lr=lr, foreach=True)
    # Its step stays out of impl compiled's graphs: it is one kernel already, and traced
    # it would be compiled again for every optimizer a process makes (past torch's
    # recompile limit, a grid worker's later jobs would run uncompiled).
    opt.step = torch.compiler.disable(opt.step)
    return opt
