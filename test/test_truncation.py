"""DEXR's switch: ext prefix ~ Geometric(p); td3/derl/exp never switch; p follows the run's
env steps, whatever the episodes' lengths."""
import numpy as np
import pytest

from dexr_ros.core.config import TruncationConfig
from dexr_ros.core.replay import PHASE_EXT, PHASE_INT
from dexr_ros.core.truncation import PhaseSelector, TruncationSchedule


def run_episode(selector, horizon):
    selector.begin_episode()
    return [selector.next_phase() for _ in range(horizon)]


@pytest.mark.parametrize('p', [0.01, 0.1, 0.5])
def test_ext_prefix_length_is_geometric(p):
    selector = PhaseSelector('dexr', TruncationSchedule(TruncationConfig(p, p)), seed=7)
    n, horizon = 4000, 2000
    lengths = []
    for _ in range(n):
        phases = run_episode(selector, horizon)
        k = selector.ext_steps
        # Once int takes over it keeps control to the end of the episode.
        assert phases[:k] == [PHASE_EXT] * k and set(phases[k:]) <= {PHASE_INT}
        lengths.append(k)
    lengths = np.array(lengths)
    mean, sd = (1 - p) / p, np.sqrt(1 - p) / p
    # 5 standard errors: fails for a wrong law (e.g. no draw before step 0 shifts it by 1).
    assert abs(lengths.mean() - mean) < 5 * sd / np.sqrt(n) + 1e-9
    p0 = (lengths == 0).mean()
    assert abs(p0 - p) < 5 * np.sqrt(p * (1 - p) / n)


@pytest.mark.parametrize('algorithm,phase', [('td3', PHASE_EXT), ('derl', PHASE_INT),
                                             ('exp', PHASE_INT)])
def test_single_phase_algorithms_never_switch(algorithm, phase):
    selector = PhaseSelector(algorithm, TruncationSchedule(TruncationConfig(1.0, 1.0)))
    for _ in range(20):
        assert set(run_episode(selector, 50)) == {phase}


def test_p_one_gives_int_everywhere_and_p_zero_ext_everywhere():
    schedule = TruncationSchedule(TruncationConfig(1.0, 0.0))
    selector = PhaseSelector('dexr', schedule)
    assert set(run_episode(selector, 100)) == {PHASE_INT}
    schedule.set(truncation_p=0.0)
    assert set(run_episode(selector, 100)) == {PHASE_EXT}


def test_p_falls_geometrically_over_the_steps_from_the_warm_up_to_the_budget():
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 1_000, 99_000))
    for t, expected in ((0, 0.01), (1_000, 0.01), (50_500, 0.01 * 0.1 ** 0.5),
                        (99_999, None), (100_000, 0.001), (10 ** 7, 0.001)):
        schedule.advance(t)
        if expected is None:
            assert schedule.p > 0.001      # the floor only at the budget's end
        else:
            assert schedule.p == pytest.approx(expected, rel=1e-12)
    schedule.advance(10)
    assert schedule.p == 0.001             # the run's step count never goes back


@pytest.mark.parametrize('length', [20, 1000])
def test_p_is_the_same_whatever_the_episodes_lengths(length):
    """The old schedule decayed per episode: with 20-step episodes it hit the floor at 2% of
    the budget. Now p at half the learning phase is the schedule's midpoint either way."""
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 1_000, 19_000))
    selector = PhaseSelector('dexr', schedule, seed=0)
    seen = {}
    for t in range(20_000):
        if t % length == 0:
            selector.begin_episode()
        schedule.advance(t)
        selector.next_phase()
        seen[t] = schedule.p
    assert seen[10_500] == pytest.approx(0.01 * 0.1 ** 0.5)
    assert seen[19_999] > 0.001 and seen[10_000] < 0.01


def test_setting_p_restarts_the_decay_from_there_to_the_same_floor_step():
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0, 10_000))
    schedule.advance(5_000)
    schedule.set(truncation_p=0.1)
    assert schedule.p == 0.1
    schedule.advance(7_500)                 # half-way from the reset to the end
    assert schedule.p == pytest.approx(0.1 * 0.01 ** 0.5)
    schedule.advance(10_000)
    assert schedule.p == pytest.approx(0.001)
    schedule.set(truncation_p=0.05)         # after the end: it stays where it is set
    schedule.advance(20_000)
    assert schedule.p == 0.05
    schedule.set(truncation_p=0.0)
    assert schedule.p == 0.0                # never raised to the floor
    schedule.set(truncation_p_final=0.0001)   # after the end: p is at the new floor
    assert schedule.p == 0.0001


def test_changing_the_floor_or_the_window_keeps_p_continuous():
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0, 10_000))
    schedule.advance(2_000)
    before = schedule.p
    schedule.set(truncation_decay_steps=20_000)
    assert schedule.p == pytest.approx(before)
    assert schedule.end == 20_000
    schedule.advance(20_000)
    assert schedule.p == pytest.approx(0.001)


def test_a_schedule_restored_from_its_state_continues_it():
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0, 10_000))
    schedule.advance(3_000)
    schedule.set(truncation_p=0.02)
    schedule.advance(6_000)
    restored = TruncationSchedule(TruncationConfig())
    restored.load_state_dict(schedule.state_dict())
    assert restored.p == schedule.p and restored.step == 6_000
    for s in (schedule, restored):
        s.advance(8_000)
    assert restored.p == schedule.p


@pytest.mark.parametrize('kwargs', [{'truncation_p': 1.5}, {'truncation_p': -0.1},
                                    {'truncation_decay_steps': -1},
                                    {'truncation_decay_start': 2.5},
                                    {'truncation_p_final': 2.0}])
def test_invalid_schedule_values_are_refused_and_change_nothing(kwargs):
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0, 900))
    schedule.advance(100)
    before = schedule.state_dict()
    with pytest.raises(ValueError):
        schedule.set(**kwargs)
    assert schedule.state_dict() == before
