"""Which reward each agent regresses on (Eq. 6 vs Eq. 7), and the intrinsic models' novelty."""
import numpy as np
import pytest
import torch

from dexr_ros.core.algorithms import Learner
from dexr_ros.core.config import AgentConfig, IntrinsicConfig, TD3Config
from dexr_ros.core.intrinsic import make_intrinsic
from dexr_ros.core.replay import Batch, ReplayBuffer

OBS, ACT = 4, 2
SMALL_TD3 = TD3Config(hidden=(16, 16), batch_size=32)


def make_batch(n=32, seed=0):
    g = torch.Generator().manual_seed(seed)
    return Batch(torch.randn(n, OBS, generator=g), torch.rand(n, ACT, generator=g) * 2 - 1,
                 torch.rand(n, generator=g), torch.randn(n, OBS, generator=g), torch.ones(n),
                 torch.zeros(n, dtype=torch.int64))


def learner(algorithm, beta):
    torch.manual_seed(0)
    cfg = AgentConfig(algorithm=algorithm, beta=beta, td3=SMALL_TD3,
                      intrinsic=IntrinsicConfig(hidden=(16, 16)))
    return Learner(OBS, ACT, np.ones(ACT, np.float32), cfg)


def record_rewards(lrn):
    seen = {}

    def recorder(name):
        def update(batch, reward):
            seen[name] = reward.clone()
            return {}
        return update

    for name, agent in lrn.agents.items():
        agent.update = recorder(name)
    return seen


@pytest.mark.parametrize('algorithm', ['dexr', 'derl', 'exp'])
def test_int_target_adds_beta_times_bonus_and_ext_never_does(algorithm):
    beta = 7.0
    lrn = learner(algorithm, beta)
    batch = make_batch()
    bonus = lrn.intrinsic.reward(batch.obs, batch.action, batch.next_obs)
    assert bonus.abs().sum() > 0           # a zero bonus would make this test vacuous
    seen = record_rewards(lrn)
    lrn.update(batch)
    assert torch.allclose(seen['int'], batch.reward + beta * bonus)
    if 'ext' in lrn.agents:
        assert torch.equal(seen['ext'], batch.reward)


def test_td3_has_no_intrinsic_model_and_learns_from_the_task_reward():
    lrn = learner('td3', beta=1000.0)
    assert lrn.intrinsic is None and list(lrn.agents) == ['ext']
    seen = record_rewards(lrn)
    batch = make_batch()
    lrn.update(batch)
    assert torch.equal(seen['ext'], batch.reward)


def test_set_beta_changes_the_int_target_and_refuses_bad_values():
    lrn = learner('dexr', beta=1.0)
    lrn.set_beta(10000)
    assert lrn.beta == 10000.0
    for bad in (-1.0, float('nan'), float('inf')):
        with pytest.raises(ValueError):
            lrn.set_beta(bad)
    assert lrn.beta == 10000.0


def test_intrinsic_model_trains_on_a_quarter_of_the_batch():
    lrn = learner('dexr', beta=1.0)
    sizes = []
    original = lrn.intrinsic.update
    lrn.intrinsic.update = lambda o, a, n: sizes.append(o.shape[0]) or original(o, a, n)
    lrn.update(make_batch(n=256))
    assert sizes == [64]


@pytest.mark.parametrize('model', ['disagreement', 'icm', 'dynamics'])
def test_trained_transitions_get_lower_reward_than_novel_ones(model):
    torch.manual_seed(0)
    cfg = IntrinsicConfig(model=model, hidden=(64, 64), lr=1e-3)
    m = make_intrinsic(OBS, ACT, cfg)
    g = torch.Generator().manual_seed(1)
    obs = torch.randn(64, OBS, generator=g) * 0.3
    act = torch.rand(64, ACT, generator=g) * 2 - 1
    nxt = obs + 0.1 * torch.cat([act, act], dim=1)       # a simple, learnable dynamics
    novel_obs = obs + 4.0                                # a region never trained on
    novel_nxt = novel_obs + 0.1 * torch.cat([act, act], dim=1)
    for _ in range(500):
        m.update(obs, act, nxt)
    seen = m.reward(obs, act, nxt).mean()
    novel = m.reward(novel_obs, act, novel_nxt).mean()
    assert seen < 0.5 * novel, (float(seen), float(novel))


def test_replay_buffer_records_phase_and_wraps():
    buf = ReplayBuffer(OBS, ACT, capacity=5, seed=0)
    for i in range(7):
        buf.add(np.full(OBS, i), np.zeros(ACT), float(i), np.full(OBS, i + 1), i == 6, i % 2)
    assert len(buf) == 5
    assert sorted(buf.reward.tolist()) == [2, 3, 4, 5, 6]
    assert buf.phase_counts() == {'ext': 3, 'int': 2}
    batch = buf.sample(100)
    assert set(batch.reward.tolist()) <= {2.0, 3.0, 4.0, 5.0, 6.0}
    # terminated transitions do not bootstrap; the rest do
    assert all((r == 6.0) == (nd == 0.0) for r, nd in zip(batch.reward.tolist(),
                                                          batch.not_done.tolist()))


@pytest.mark.parametrize('model', ['disagreement', 'dynamics'])
@pytest.mark.parametrize('target', ['next_obs', 'delta'])
def test_forward_models_regress_on_the_configured_target(model, target):
    """The official Disagreement code and URLB predict s' (not s' - s): with every output
    weight zeroed the predictions are the output biases, so the loss is a known function of
    the target alone."""
    cfg = IntrinsicConfig(model=model, hidden=(8, 8), target=target)
    m = make_intrinsic(OBS, ACT, cfg)
    stack = next(iter(m.stacks().values()))
    with torch.no_grad():
        stack.layers[-1].weight.zero_()
        stack.layers[-1].bias.zero_()
    b = make_batch(n=16, seed=3)
    aim = b.next_obs if target == 'next_obs' else b.next_obs - b.obs
    per_model = aim.pow(2).mean()
    slots = cfg.ensemble_size if model == 'disagreement' else 1
    assert torch.allclose(m.loss(b.obs, b.action, b.next_obs), slots * per_model, rtol=1e-5)


def test_the_default_target_is_the_next_state():
    assert IntrinsicConfig().target == 'next_obs'
    with pytest.raises(ValueError, match='intrinsic target'):
        AgentConfig(intrinsic=IntrinsicConfig(target='features')).validate()
