"""Intrinsic reward models b(s, a, s') and the factory that builds one by name."""
from .base import IntrinsicModel
from .disagreement import Disagreement
from .dynamics import Dynamics
from .icm import ICM

MODELS = {'disagreement': Disagreement, 'icm': ICM, 'dynamics': Dynamics}


def make_intrinsic(obs_dim, act_dim, cfg, members=1, generators=None, precision='fp32'):
    """The model cfg.model names, with one slot per population member (1: a single run)."""
    try:
        cls = MODELS[cfg.model]
    except KeyError:
        raise ValueError(f'unknown intrinsic model {cfg.model!r}; choose from {sorted(MODELS)}')
    return cls(obs_dim, act_dim, cfg, members, generators, precision)


__all__ = ['IntrinsicModel', 'Disagreement', 'Dynamics', 'ICM', 'MODELS', 'make_intrinsic']
