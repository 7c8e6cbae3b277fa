"""Task registry: spaces, the hidden goal, sparse rewards, mazes no constant push solves."""
import numpy as np
import pytest

from dexr_ros.core.tasks import MAZES, TASK_IDS, make_task, task_info


@pytest.mark.parametrize('layout', sorted(MAZES))
def test_no_constant_action_reaches_the_goal(layout):
    env = make_task(f'PointMaze-{layout}')
    for angle in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        action = np.array([np.cos(angle), np.sin(angle)], np.float32)
        env.reset(seed=0)
        for _ in range(1000):
            _, reward, terminated, truncated, _ = env.step(action)
            assert reward == 0.0 and not terminated, (layout, angle)
            if truncated:
                break


def test_pointmaze_hides_the_goal_and_pays_one_on_reaching_it():
    env = make_task('PointMaze-MediumUMaze')
    obs, _ = env.reset(seed=0)
    assert obs.shape == (4,) and obs.dtype == np.float32     # position and velocity only
    maze = env.unwrapped.maze
    goal = env.unwrapped.goal
    # Put the point on the goal: the next step pays 1 and terminates.
    env.unwrapped.point_env.set_state(np.array([*goal]), np.zeros(2))
    _, reward, terminated, _, info = env.step(np.zeros(2, np.float32))
    assert reward == 1.0 and terminated and info['success']
    assert maze is not None


def test_sparse_locomotion_pays_only_above_the_speed_threshold():
    env = make_task('SparseHopper')
    env.reset(seed=0)
    rewards = [env.step(env.action_space.sample())[1] for _ in range(50)]
    assert set(rewards) <= {0.0, 1.0}
    assert task_info('SparseHopper').sparse and not task_info('Hopper').sparse


def test_every_registered_task_builds():
    for task in TASK_IDS:
        env = make_task(task)
        obs, _ = env.reset(seed=0)
        assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
        env.close()


@pytest.mark.parametrize('layout', sorted(MAZES))
def test_the_goal_is_pinned_to_its_cell_centre_while_the_start_varies(layout):
    env = make_task(f'PointMaze-{layout}')
    maze = env.unwrapped.maze
    centre = maze.unique_goal_locations[0]
    goals, starts = [], []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        goals.append(env.unwrapped.goal.copy())
        starts.append(obs[:2].copy())
    assert np.allclose(goals, centre, atol=0.0)           # gymnasium-robotics jitters it
    # Success is judged against the pinned goal (the point on the centre succeeds).
    env.reset(seed=1)
    env.unwrapped.point_env.set_state(centre.copy(), np.zeros(2))
    assert env.step(np.zeros(2, np.float32))[4]['success']
    assert np.ptp(np.asarray(starts), axis=0).max() > 0.05        # the start still varies
