"""Config: YAML/dict round trip, what users type (10000, '1e-3') accepted, unknown keys named."""
import pytest

from dexr_ros.core.config import RunConfig, from_dict, to_dict
from dexr_ros.core.tasks import TASK_IDS, paper_truncation


def test_round_trip_through_a_plain_dict():
    cfg = RunConfig()
    assert from_dict(RunConfig, to_dict(cfg)) == cfg


def test_user_typed_numbers_are_coerced_to_float():
    cfg = from_dict(RunConfig, {'agent': {'beta': 10000, 'intrinsic': {'lr': '1e-3'}}})
    assert cfg.agent.beta == 10000.0 and isinstance(cfg.agent.beta, float)
    assert cfg.agent.intrinsic.lr == 1e-3


def test_unknown_keys_are_named():
    with pytest.raises(ValueError, match='betta'):
        from_dict(RunConfig, {'agent': {'betta': 1.0}})


def test_validation_names_the_bad_field():
    with pytest.raises(ValueError, match='algorithm'):
        from_dict(RunConfig, {'agent': {'algorithm': 'ppo'}}).validate()
    with pytest.raises(ValueError, match='beta'):
        from_dict(RunConfig, {'agent': {'beta': -1}}).validate()


def test_paper_truncation_table():
    assert len(TASK_IDS) == 14
    assert paper_truncation('PointMaze-LargeMaze').truncation_p == 0.01
    hopper = paper_truncation('Hopper')
    assert (hopper.truncation_p, hopper.truncation_p_final) == (0.01, 0.001)
    assert hopper.truncation_decay < 1.0
    assert paper_truncation('Ant').truncation_decay == 1.0


def test_paper_truncation_decays_to_the_floor_over_the_budget():
    from dexr_ros.core.truncation import TruncationSchedule
    cfg = paper_truncation('Hopper', steps=100_000)     # 100 full-length episodes
    schedule = TruncationSchedule(cfg)
    for _ in range(99):
        schedule.end_episode()
    assert schedule.p > cfg.truncation_p_final
    schedule.end_episode()
    assert schedule.p == pytest.approx(cfg.truncation_p_final, rel=1e-3)
    assert paper_truncation('SparseHopper', steps=100_000).truncation_decay == 1.0


def test_start_steps_are_td3s_own():
    from dexr_ros.core.config import paper_start_steps
    assert paper_start_steps('HalfCheetah') == paper_start_steps('SparseAnt') == 10_000
    assert paper_start_steps('Hopper') == paper_start_steps('PointMaze-LargeUMaze') == 1_000
