"""DEXR's truncation schedule and the per-episode choice of which actor acts (Algorithm 1)."""
import numpy as np

from .config import TRUNCATION_FIELDS, TruncationConfig
from .replay import PHASE_EXT, PHASE_INT
from .spec import spec_of


class TruncationSchedule:
    """p as a function of the run's env-step count t (Section 4, A.1, A.5).

    p holds at truncation_p until t0 = truncation_decay_start (the end of the random warm-up),
    falls geometrically in t to truncation_p_final at t1 = t0 + truncation_decay_steps, and
    stays there. A.5 gives only the two ends; geometric, because it makes the ext prefix's
    expected length 1/p grow by the same factor per env step (from the effective horizon
    1/(1 - gamma) toward H), the step-count analogue of the usual multiplicative decay. It is a
    function of steps, not episodes: where episodes end early (Hopper, Walker2d fall) a
    per-episode decay reaches the floor within the first few percent of the budget.
    With several actors t is the run's total (the learner's count), not one actor's.
    """

    def __init__(self, cfg=TruncationConfig()):
        self.cfg = cfg.validate()
        self.step = 0                        # the run's env steps so far (advance() moves it)
        # (step, p) the decay starts from: the config's, or where p was last changed.
        self._anchor = (cfg.truncation_decay_start, cfg.truncation_p)

    @property
    def p_final(self):
        return self.cfg.truncation_p_final

    @property
    def end(self):
        """The run step at which p reaches its floor."""
        return self.cfg.truncation_decay_start + self.cfg.truncation_decay_steps

    def p_at(self, t):
        t0, p0 = self._anchor
        p1 = self.cfg.truncation_p_final
        # Never up to the floor (a p set below it stays), and a p set after the decay's end
        # stays where it was set.
        if p0 <= p1 or t <= t0 or t0 >= self.end:
            return p0
        if t >= self.end:
            return p1
        return p0 * (p1 / p0) ** ((t - t0) / (self.end - t0))

    @property
    def p(self):
        return self.p_at(self.step)

    def advance(self, run_step):
        """The run has taken `run_step` env steps (never goes back)."""
        self.step = max(self.step, int(run_step))

    def set(self, truncation_p=None, truncation_p_final=None, truncation_decay_start=None,
            truncation_decay_steps=None):
        """Change the schedule mid-run (the ROS parameters call this). It applies from the
        current step: p falls from its current value (or the one set: setting p resets it)
        to the floor at the (new) end step; past that end a new floor is the new p. Invalid
        values raise and change nothing."""
        c = self.cfg
        new = TruncationConfig(
            c.truncation_p if truncation_p is None else float(truncation_p),
            c.truncation_p_final if truncation_p_final is None else float(truncation_p_final),
            c.truncation_decay_start if truncation_decay_start is None
            else _whole(truncation_decay_start, 'truncation_decay_start'),
            c.truncation_decay_steps if truncation_decay_steps is None
            else _whole(truncation_decay_steps, 'truncation_decay_steps')).validate()
        p_now = new.truncation_p if truncation_p is not None else self.p
        if truncation_p is None and self.step >= new.truncation_decay_start + \
                new.truncation_decay_steps and new.truncation_decay_steps > 0:
            p_now = new.truncation_p_final      # past the decay's end p is at the (new) floor
        self.cfg = new
        self._anchor = (max(self.step, new.truncation_decay_start), p_now)

    def state_dict(self):
        return {'config': {f: getattr(self.cfg, f) for f in TRUNCATION_FIELDS},
                'step': self.step, 'anchor': list(self._anchor)}

    def load_state_dict(self, state):
        cfg = TruncationConfig(**{f: state['config'][f] for f in TRUNCATION_FIELDS}).validate()
        step, (a_step, a_p) = int(state['step']), state['anchor']
        if step < 0 or not 0.0 <= float(a_p) <= 1.0:
            raise ValueError(f'bad truncation schedule state: step {step}, anchor {a_p}')
        self.cfg, self.step, self._anchor = cfg, step, (int(a_step), float(a_p))


def _whole(value, name):
    if float(value) != int(value):
        raise ValueError(f'{name} must be a whole number of env steps, got {value}')
    return int(value)


class PhaseSelector:
    """Who acts at each step of an episode, for every algorithm: the one collection code path.

    dexr: ext acts until a flag drawn with probability p before each step (the first before
    step 0) fires, then int acts to the end (Algorithm 1, lines 4-14): the ext prefix length is
    Geometric(p) on {0, 1, ...}. derl and exp: int always. td3: ext always.
    """

    def __init__(self, algorithm, schedule, seed=0, rng=None):
        self.algorithm = algorithm
        self.collects = spec_of(algorithm).collects     # refuses an unknown algorithm
        self.schedule = schedule
        self.rng = rng if rng is not None else np.random.default_rng(seed)
        self.phase = PHASE_EXT
        self.ext_steps = 0
        self.switched = False

    def state_dict(self):
        """Where the episode in flight stands, and the switch's generator."""
        return {'phase': int(self.phase), 'ext_steps': self.ext_steps,
                'switched': self.switched, 'rng': self.rng.bit_generator.state}

    def load_state_dict(self, state):
        self.phase, self.ext_steps = int(state['phase']), int(state['ext_steps'])
        self.switched = bool(state['switched'])
        self.rng.bit_generator.state = state['rng']

    def begin_episode(self):
        self.phase = PHASE_INT if self.collects == 'int' else PHASE_EXT
        self.ext_steps = 0
        self.switched = False

    def next_phase(self):
        """The phase of the coming step (draws DEXR's truncation flag while ext still acts)."""
        if self.collects == 'switch' and self.phase == PHASE_EXT:
            if self.rng.random() < self.schedule.p:
                self.phase = PHASE_INT
        if self.phase == PHASE_EXT:
            self.ext_steps += 1
        else:
            self.switched = True  # int acted in this episode (DEXR: the truncation fired)
        return self.phase
