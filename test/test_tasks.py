"""Task registry: spaces, the hidden goal, sparse rewards, mazes no constant push solves."""
import re
import warnings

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
    point = env.unwrapped.point_env
    assert np.allclose(obs, np.concatenate([point.data.qpos, point.data.qvel]), atol=1e-6)
    goal = env.unwrapped.goal
    # Away from the goal a step pays 0 and goes on.
    _, reward, terminated, _, info = env.step(np.zeros(2, np.float32))
    assert reward == 0.0 and not terminated and not info['success']
    # Put the point on the goal: the next step pays 1 and terminates.
    point.set_state(np.array([*goal]), np.zeros(2))
    _, reward, terminated, _, info = env.step(np.zeros(2, np.float32))
    assert reward == 1.0 and terminated and info['success']


def test_sparse_locomotion_pays_only_above_the_speed_threshold():
    env = make_task('SparseHopper')
    env.reset(seed=0)
    hopper = env.unwrapped
    paid = {}
    for speed in (0.0, 3.0):       # the threshold is 1 m/s
        env.reset(seed=0)
        qvel = hopper.init_qvel.copy()
        qvel[0] = speed
        hopper.set_state(hopper.init_qpos.copy(), qvel)
        _, reward, _, _, info = env.step(np.zeros(env.action_space.shape, np.float32))
        assert reward == float(info['x_velocity'] > 1.0)
        paid[speed] = reward
    assert paid == {0.0: 0.0, 3.0: 1.0}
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


def test_any_gymnasium_box_env_is_a_task_with_its_own_spaces_and_horizon():
    info = task_info('gym:Pendulum-v1')
    assert info.family == 'external' and info.horizon == 200 and not info.has_success
    env = make_task('gym:Pendulum-v1')
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (3,)
    assert env.action_space.high.tolist() == [2.0]
    steps, done = 0, False
    while not done:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        steps, done = steps + 1, term or trunc
    assert steps == 200                                   # the env's own time limit
    assert task_info('gym:InvertedPendulum-v5').horizon == 1000


def test_a_users_factory_is_a_task_and_asymmetric_bounds_are_rescaled():
    env = make_task('user_envs:make_drift', horizon=7)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32
    assert env.action_space.low.tolist() == [-1.0] and env.action_space.high.tolist() == [1.0]
    env.step(np.array([-1.0], np.float32))
    assert env.unwrapped.last_action == pytest.approx(0.0)           # -1 -> the env's low, 0
    for _ in range(5):
        _, _, _, trunc, _ = env.step(np.zeros(1, np.float32))
    assert env.step(np.zeros(1, np.float32))[3]                      # horizon 7 truncates


@pytest.mark.parametrize('task,reason', [
    ('gym:CartPole-v1', 'action space is Discrete(2)'),
    ('user_envs:make_dict_env', 'observation space is Dict'),
    ('gym:NoSuchEnv-v0', 'gymnasium cannot make'),
    ('user_envs:nothing_here', 'cannot find nothing_here'),
    ('NoSuchTask', 'unknown task'),
])
def test_tasks_that_cannot_be_trained_are_refused_with_one_line(task, reason):
    with pytest.raises(ValueError, match=re.escape(reason)):
        task_info(task)


def test_mujoco_warnings_are_python_warnings_shown_once_per_message(capfd):
    # HalfCheetah-v5's model makes MuJoCo warn at every compile; printed by MuJoCo itself, a
    # population run wrote it 40 times to its log.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('default')
        for _ in range(3):
            make_task('HalfCheetah').close()
    notices = [w for w in caught if 'settotalmass' in str(w.message)]
    assert len(notices) == 1 and issubclass(notices[0].category, RuntimeWarning)
    assert 'settotalmass' not in capfd.readouterr().err
    # Under -W error a warning would raise inside MuJoCo's C code, which aborts the process;
    # it is printed instead and the env still builds.
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        make_task('HalfCheetah').close()
    assert 'MuJoCo warning: compiler attribute \'settotalmass\'' in capfd.readouterr().err


def test_each_task_bounds_the_values_a_transition_may_carry():
    """Sparse tasks pay 0 or 1, dense locomotion less than 1000 a step, a gym: env's spaces
    bound its observations; a parameter sets the bound where a task has none (issue 42)."""
    from dexr_ros.core.tasks import EXTERNAL_REWARD_BOUND, value_bounds
    maze = value_bounds('PointMaze-MediumUMaze')
    zeros4, zeros2 = np.zeros(4, np.float32), np.zeros(2, np.float32)
    assert maze.reward == 1.0 and maze.problem(zeros4, zeros2, 1.0, zeros4) is None
    assert 'reward 1e+30 outside the task bound +-1' in maze.problem(zeros4, zeros2, 1e30, zeros4)
    assert 'action outside' in maze.problem(zeros4, zeros2 + 1.5, 0.0, zeros4)
    assert value_bounds('SparseHopper').reward == 1.0
    assert value_bounds('Hopper').reward == 1000.0
    assert value_bounds('Hopper', max_abs_reward=50.0).reward == 50.0
    pendulum = value_bounds('gym:Pendulum-v1')      # obs in [-1, 1] x [-1, 1] x [-8, 8]
    assert pendulum.reward == EXTERNAL_REWARD_BOUND
    ok, action = np.array([1.0, 0.0, 8.0], np.float32), np.zeros(1, np.float32)
    assert pendulum.problem(ok, action, -16.0, ok) is None
    assert 'next_observation outside' in pendulum.problem(ok, action, 0.0, ok * [1, 1, 2])
