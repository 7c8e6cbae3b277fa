"""The one Adam of the core: fused (one kernel per step) where torch has it."""
import torch


def adam(params, lr):
    try:
        return torch.optim.Adam(params, lr=lr, fused=True)
    except (RuntimeError, TypeError):  # a torch without fused Adam for these tensors
        return torch.optim.Adam(params, lr=lr, foreach=True)
