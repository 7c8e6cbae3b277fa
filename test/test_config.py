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
    assert paper_truncation('PointMaze-LargeMaze', 50_000).truncation_p == 0.01
    hopper = paper_truncation('Hopper', 100_000, 1_000)
    assert (hopper.truncation_p, hopper.truncation_p_final) == (0.01, 0.001)
    # A.5's decay runs from the end of the warm-up to the end of the budget, in env steps.
    assert (hopper.truncation_decay_start, hopper.truncation_decay_steps) == (1_000, 99_000)
    assert paper_truncation('Ant', 100_000).truncation_decay_steps == 0
    assert paper_truncation('SparseHopper', 100_000).truncation_decay_steps == 0


def test_a_config_recorded_with_the_per_episode_decay_reads_as_its_intent():
    old = {'steps': 30_000, 'start_steps': 1_000,
           'truncation': {'truncation_p': 0.01, 'truncation_p_final': 0.001,
                          'truncation_decay': 0.977}}
    t = from_dict(RunConfig, old).truncation
    assert (t.truncation_decay_start, t.truncation_decay_steps) == (1_000, 29_000)
    old['truncation'] = {'truncation_p': 0.01, 'truncation_p_final': 0.01,
                         'truncation_decay': 1.0}
    assert from_dict(RunConfig, old).truncation.truncation_decay_steps == 0


def test_start_steps_are_td3s_own():
    from dexr_ros.core.config import paper_start_steps
    assert paper_start_steps('HalfCheetah') == paper_start_steps('SparseAnt') == 10_000
    assert paper_start_steps('Hopper') == paper_start_steps('PointMaze-LargeUMaze') == 1_000


def test_a_run_recorded_before_the_intrinsic_target_existed_reads_as_delta():
    """Runs made before 2026-12-22 predicted s' - s; resuming one must go on that way, while a
    user's partial file gets the new default."""
    record = to_dict(RunConfig())
    del record['agent']['intrinsic']['target']
    assert from_dict(RunConfig, record).agent.intrinsic.target == 'delta'
    partial = {'agent': {'intrinsic': {'model': 'icm'}}}
    assert from_dict(RunConfig, partial).agent.intrinsic.target == 'next_obs'
