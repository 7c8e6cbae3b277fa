"""p follows the run's env steps in the runner, whatever the episodes' lengths (issue 25)."""
import csv

import pytest

from dexr_ros.core.config import AgentConfig, IntrinsicConfig, RunConfig, TD3Config
from dexr_ros.core.tasks import paper_truncation
from dexr_ros.core.truncation import TruncationSchedule
from dexr_ros.runners.train import Trainer

STEPS, WARM_UP = 2200, 200


def run(tmp_path, task):
    cfg = RunConfig(task=task, steps=STEPS, start_steps=WARM_UP, eval_every=0, eval_episodes=0,
                    log_every=200, threads=1, truncation=paper_truncation(task, STEPS, WARM_UP),
                    agent=AgentConfig(algorithm='dexr', td3=TD3Config(hidden=(8, 8),
                                                                      batch_size=16),
                                      intrinsic=IntrinsicConfig(hidden=(8, 8))))
    Trainer(cfg, tmp_path, progress=False, tensorboard=False).train()
    return cfg, list(csv.DictReader(open(tmp_path / 'episodes.csv'))), \
        list(csv.DictReader(open(tmp_path / 'train.csv')))


@pytest.mark.parametrize('task,length', [('user_envs:make_falling_drift', 20),
                                         ('user_envs:make_long_drift', 1000)])
def test_p_follows_the_steps_from_warm_up_to_budget_for_short_and_long_episodes(tmp_path, task,
                                                                                length):
    cfg, episodes, train = run(tmp_path, task)
    t = cfg.truncation
    assert (t.truncation_p, t.truncation_p_final) == (0.01, 0.001)
    assert {int(e['length']) for e in episodes} == {length}
    schedule = TruncationSchedule(t)
    for e in episodes:           # p in force at the episode's last step (env_steps - 1)
        assert float(e['truncation_p']) == pytest.approx(schedule.p_at(int(e['env_steps']) - 1))
    p = {int(e['env_steps']): float(e['truncation_p']) for e in episodes}
    middle = WARM_UP + (STEPS - WARM_UP) // 2                     # 1200
    if length == 20:
        assert p[middle] == pytest.approx(0.01 * 0.1 ** 0.5, rel=2e-3)    # the midpoint
    else:
        # Episodes end at steps 1000 and 2000: 40% and 90% of the way, in env steps.
        assert p[1000] == pytest.approx(0.01 * 0.1 ** (799 / 2000))
        assert p[2000] == pytest.approx(0.01 * 0.1 ** (1799 / 2000))
    assert min(p.values()) > t.truncation_p_final     # the floor only at the budget's end
    # int's share of each window's steps, logged in train.csv, is what the episodes that
    # window holds say (their length less ext's prefix); 20-step episodes tile the windows.
    assert len(train) == (STEPS - WARM_UP) // 200
    if length == 20:
        for row in train:
            end = int(row['env_steps'])
            inside = [e for e in episodes if end - 200 < int(e['env_steps']) <= end]
            int_steps = sum(int(e['length']) - int(e['ext_steps']) for e in inside)
            assert float(row['int_share']) == pytest.approx(int_steps / 200), end
        assert any(float(r['int_share']) > 0 for r in train)    # int did act
