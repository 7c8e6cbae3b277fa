"""DEXR's truncation schedule and the per-episode choice of which actor acts (Algorithm 1)."""
import numpy as np

from .config import TruncationConfig
from .replay import PHASE_EXT, PHASE_INT


class TruncationSchedule:
    """p, its floor and its per-episode multiplicative decay (A.1: from 1 - gamma toward 1/H)."""

    def __init__(self, cfg=TruncationConfig()):
        cfg.validate()
        self.p = cfg.truncation_p
        self.p_final = cfg.truncation_p_final
        self.decay = cfg.truncation_decay

    def set(self, truncation_p=None, truncation_p_final=None, truncation_decay=None):
        """Change the schedule mid-run (the ROS parameters call this); setting p resets it."""
        new = TruncationConfig(
            self.p if truncation_p is None else float(truncation_p),
            self.p_final if truncation_p_final is None else float(truncation_p_final),
            self.decay if truncation_decay is None else float(truncation_decay)).validate()
        self.p, self.p_final, self.decay = new.truncation_p, new.truncation_p_final, \
            new.truncation_decay

    def end_episode(self):
        # Decay toward the floor, never up to it: a p set below the floor stays where it is.
        if self.p > self.p_final:
            self.p = max(self.p_final, self.p * self.decay)

    def state_dict(self):
        return {'truncation_p': self.p, 'truncation_p_final': self.p_final,
                'truncation_decay': self.decay}


class PhaseSelector:
    """Who acts at each step of an episode, for every algorithm: the one collection code path.

    dexr: ext acts until a flag drawn with probability p before each step (the first before
    step 0) fires, then int acts to the end (Algorithm 1, lines 4-14): the ext prefix length is
    Geometric(p) on {0, 1, ...}. derl and exp: int always. td3: ext always.
    """

    def __init__(self, algorithm, schedule, seed=0, rng=None):
        if algorithm not in ('dexr', 'td3', 'exp', 'derl'):
            raise ValueError(f'unknown algorithm {algorithm!r}')
        self.algorithm = algorithm
        self.schedule = schedule
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        self.phase = PHASE_EXT
        self.ext_steps = 0
        self.switched = False

    def begin_episode(self):
        self.phase = PHASE_INT if self.algorithm in ('derl', 'exp') else PHASE_EXT
        self.ext_steps = 0
        self.switched = False

    def next_phase(self):
        """The phase of the coming step (draws DEXR's truncation flag while ext still acts)."""
        if self.algorithm == 'dexr' and self.phase == PHASE_EXT:
            if self.rng.random() < self.schedule.p:
                self.phase = PHASE_INT
        if self.phase == PHASE_EXT:
            self.ext_steps += 1
        else:
            self.switched = True  # int acted in this episode (DEXR: the truncation fired)
        return self.phase

    def end_episode(self):
        self.schedule.end_episode()
