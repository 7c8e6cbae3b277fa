"""The acting code path: which actor's action is taken, warm-up, noise and bounds."""
import numpy as np
import pytest
import torch

from dexr_ros.core.collection import ActingPolicy, make_actors
from dexr_ros.core.config import TruncationConfig
from dexr_ros.core.replay import PHASE_EXT, PHASE_INT
from dexr_ros.core.truncation import TruncationSchedule

HIGH = np.array([1.0, 0.5], np.float32)


def constant_actors(algorithm):
    """ext always outputs +max_action, int always -max_action, so actions reveal the actor."""
    actors = make_actors(algorithm, 3, 2, HIGH, (4,))
    for name, actor in actors.items():
        with torch.no_grad():
            for p in actor.parameters():
                p.zero_()
            actor.net[-1].bias.fill_(10.0 if name == 'ext' else -10.0)
    return actors


@pytest.mark.parametrize('algorithm,sign,phase', [('td3', 1, PHASE_EXT), ('derl', -1, PHASE_INT),
                                                  ('exp', -1, PHASE_INT)])
def test_the_algorithms_actor_acts(algorithm, sign, phase):
    policy = ActingPolicy(algorithm, constant_actors(algorithm),
                          TruncationSchedule(TruncationConfig(0.5, 0.5)), HIGH,
                          expl_noise=0.0, start_steps=0)
    for _ in range(3):
        policy.begin_episode()
        for _ in range(20):
            action, got = policy.step(np.zeros(3))
            assert got == phase
            np.testing.assert_allclose(action, sign * HIGH, rtol=1e-5)


def test_dexr_switches_from_the_ext_actor_to_the_int_actor():
    policy = ActingPolicy('dexr', constant_actors('dexr'),
                          TruncationSchedule(TruncationConfig(0.2, 0.2)), HIGH,
                          expl_noise=0.0, seed=4)
    policy.begin_episode()
    steps = [policy.step(np.zeros(3)) for _ in range(100)]
    k = policy.selector.ext_steps
    assert 0 < k < 100
    assert all(ph == PHASE_EXT and a[0] > 0 for a, ph in steps[:k])
    assert all(ph == PHASE_INT and a[0] < 0 for a, ph in steps[k:])


def test_warm_up_is_uniform_and_noise_stays_in_bounds():
    policy = ActingPolicy('td3', constant_actors('td3'),
                          TruncationSchedule(TruncationConfig()), HIGH, expl_noise=0.5,
                          start_steps=500)
    policy.begin_episode()
    warm = np.array([policy.step(np.zeros(3))[0] for _ in range(500)])
    assert (np.abs(warm) <= HIGH).all() and warm[:, 0].std() > 0.5   # uniform on [-1, 1]
    noisy = np.array([policy.step(np.zeros(3))[0] for _ in range(200)])
    assert (np.abs(noisy) <= HIGH + 1e-6).all()
    assert (noisy[:, 0] < HIGH[0]).any()          # noise moved some actions off the bound
