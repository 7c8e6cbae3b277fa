"""Which agents each algorithm of the TD3 family has, which is evaluated, and who acts in which
phase: the table the learners, the collection and the weights topic read."""
from dataclasses import dataclass

from .replay import PHASE_EXT, PHASE_INT


@dataclass(frozen=True)
class AlgorithmSpec:
    agents: tuple           # 'ext' learns from r (Eq. 6), 'int' from r + beta * b (Eq. 7)
    evaluated: str          # the deterministic actor rolled out in evaluation
    # Who collects: 'ext' or 'int' for every step, or 'switch': DEXR's ext prefix, then int.
    collects: str

    @property
    def uses_intrinsic(self):
        return 'int' in self.agents


SPECS = {
    'td3': AlgorithmSpec(agents=('ext',), evaluated='ext', collects='ext'),
    # Exp's one agent is intrinsically motivated, so it is the 'int' agent; it is also evaluated.
    'exp': AlgorithmSpec(agents=('int',), evaluated='int', collects='int'),
    'derl': AlgorithmSpec(agents=('ext', 'int'), evaluated='ext', collects='int'),
    'dexr': AlgorithmSpec(agents=('ext', 'int'), evaluated='ext', collects='switch'),
}
PHASE_AGENT = {PHASE_EXT: 'ext', PHASE_INT: 'int'}


def spec_of(algorithm):
    try:
        return SPECS[algorithm]
    except KeyError:
        raise ValueError(f'unknown algorithm {algorithm!r}; choose from {sorted(SPECS)}')
