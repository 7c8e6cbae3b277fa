"""DEXR's switch: ext prefix ~ Geometric(p); td3/derl/exp never switch; the schedule decays."""
import numpy as np
import pytest

from dexr_ros.core.config import TruncationConfig
from dexr_ros.core.replay import PHASE_EXT, PHASE_INT
from dexr_ros.core.truncation import PhaseSelector, TruncationSchedule


def run_episode(selector, horizon):
    selector.begin_episode()
    phases = [selector.next_phase() for _ in range(horizon)]
    selector.end_episode()
    return phases


@pytest.mark.parametrize('p', [0.01, 0.1, 0.5])
def test_ext_prefix_length_is_geometric(p):
    selector = PhaseSelector('dexr', TruncationSchedule(TruncationConfig(p, p, 1.0)), seed=7)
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
    selector = PhaseSelector(algorithm, TruncationSchedule(TruncationConfig(1.0, 1.0, 1.0)))
    for _ in range(20):
        assert set(run_episode(selector, 50)) == {phase}


def test_p_one_gives_int_everywhere_and_p_zero_ext_everywhere():
    schedule = TruncationSchedule(TruncationConfig(1.0, 0.0, 1.0))
    selector = PhaseSelector('dexr', schedule)
    assert set(run_episode(selector, 100)) == {PHASE_INT}
    schedule.set(truncation_p=0.0)
    assert set(run_episode(selector, 100)) == {PHASE_EXT}


def test_schedule_decays_to_its_floor_and_can_be_reset():
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0.5))
    seen = []
    for _ in range(6):
        schedule.end_episode()
        seen.append(schedule.p)
    assert seen[:3] == pytest.approx([0.005, 0.0025, 0.00125])
    assert seen[3:] == [0.001] * 3
    schedule.set(truncation_p=0.2)
    assert schedule.p == 0.2 and schedule.p_final == 0.001
    schedule.set(truncation_p=0.0)
    schedule.end_episode()
    assert schedule.p == 0.0      # decay never raises p to the floor


@pytest.mark.parametrize('kwargs', [{'truncation_p': 1.5}, {'truncation_p': -0.1},
                                    {'truncation_decay': 0.0}, {'truncation_decay': 1.01},
                                    {'truncation_p_final': 2.0}])
def test_invalid_schedule_values_are_refused_and_change_nothing(kwargs):
    schedule = TruncationSchedule(TruncationConfig(0.01, 0.001, 0.9))
    before = schedule.state_dict()
    with pytest.raises(ValueError):
        schedule.set(**kwargs)
    assert schedule.state_dict() == before
