"""The message border: numpy <-> dexr_msgs conversion and validation, in one place.

Float arrays cross without per-element Python copies: array('f').frombytes on send and
np.frombuffer on receipt (DESIGN.md: ~1 ms and ~15 us for 1M floats, against 75 ms for a list).
Every check raises Rejected with a reason the node logs (throttled) and counts.
"""
from array import array

import numpy as np

from ..security.auth import refusal_kind

PHASES = (0, 1)


class Rejected(ValueError):
    """A message refused at the border; str() is the reason."""


def to_f32(values):
    """A float32[] field value from any array-like, copied once in C."""
    out = array('f')
    out.frombytes(np.ascontiguousarray(values, dtype=np.float32).tobytes())
    return out


def from_f32(field):
    """A read-only float32 view of a received float32[] field (no copy)."""
    return np.frombuffer(field, dtype=np.float32)


def finite_vector(field, length, what):
    v = from_f32(field)
    if v.shape[0] != length:
        raise Rejected(f'{what} has {v.shape[0]} values, expected {length}')
    if not np.isfinite(v).all():
        raise Rejected(f'{what} contains NaN or inf')
    return v


def check_action(msg, act_dim, max_action):
    a = finite_vector(msg.action, act_dim, 'action')
    if (np.abs(a) > max_action * (1 + 1e-5) + 1e-6).any():
        raise Rejected(f'action outside the bounds +-{np.round(max_action, 3).tolist()}')
    if msg.phase not in PHASES:
        raise Rejected(f'unknown phase {msg.phase}')
    if not 0.0 <= msg.truncation_p <= 1.0:     # NaN fails this too
        raise Rejected(f'truncation_p {msg.truncation_p} is not a probability')
    if len(msg.sample):
        finite_vector(msg.sample, act_dim, 'sample')
    return a


def check_observation(msg, obs_dim):
    return finite_vector(msg.observation, obs_dim, 'observation')


def check_transition(msg, obs_dim, act_dim, bounds=None):
    """The transition's arrays and reward; `bounds` (core.tasks.ValueBounds) also refuses
    values no step of the task can give (issue 42: a genuine key may still carry a lie)."""
    obs = finite_vector(msg.observation, obs_dim, 'observation')
    nxt = finite_vector(msg.next_observation, obs_dim, 'next_observation')
    act = finite_vector(msg.action, act_dim, 'action')
    if not np.isfinite(msg.reward):
        raise Rejected('reward is NaN or inf')
    if bounds is not None:
        problem = bounds.problem(obs, act, float(msg.reward), nxt)
        if problem:
            raise Rejected(problem)
    if msg.phase not in PHASES:
        raise Rejected(f'unknown phase {msg.phase}')
    if msg.actor_steps < 1:
        raise Rejected('actor_steps must count from 1')
    return obs, act, float(msg.reward), nxt


def weights_fields(packet, msg):
    """Fill a PolicyWeights message from a serialization.WeightsPacket."""
    msg.version = packet.version
    msg.names = list(packet.names)
    msg.ranks = [int(r) for r in packet.ranks]
    msg.dims = [int(d) for d in packet.dims]
    msg.data = to_f32(packet.data)
    msg.checksum = packet.checksum
    return msg


class RejectCounter:
    """Counts refusals by kind and logs each kind at most every few seconds (per kind, so a
    second kind of refusal in the same window is not hidden behind the first).

    A kind is what was refused and the reason with its numbers taken out ("weights: version
    N is not newer than N"), at most MAX_KINDS of them (then "<what>: other", one per kind of
    message), each with its
    count and its latest example: memory stays flat under a flood of bad messages whatever
    values they carry.
    """
    MAX_KINDS = 32

    def __init__(self, logger, period=5.0):
        self.logger = logger
        self.period = period
        self.counts = {}
        self.last = {}          # kind -> the latest full reason
        self.logged = {}

    def kind_of(self, what, reason):
        kind = refusal_kind(what, reason)
        if kind not in self.counts and len(self.counts) >= self.MAX_KINDS:
            kind = f'{what}: other'
        return kind

    def __call__(self, what, reason):
        import time
        kind = self.kind_of(what, reason)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        self.last[kind] = f'{what}: {str(reason)[:200]}'
        now = time.monotonic()
        if now - self.logged.get(kind, -1e9) >= self.period:
            self.logged[kind] = now
            self.logger.warning(f'refused {self.last[kind]} (x{self.counts[kind]} of this '
                                'kind)')

    @property
    def total(self):
        return sum(self.counts.values())
