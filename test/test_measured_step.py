"""The observation, reward and termination computed from reported joint states equal what the
task's env.step returns, step for step (the adapter's training signal is the runner's)."""
import numpy as np
import pytest

from dexr_ros.core.measured_step import MeasuredStep
from dexr_ros.core.tasks import make_task


@pytest.mark.parametrize('task', ['Hopper', 'SparseWalker2d', 'HalfCheetah'])
def test_a_step_from_joint_states_equals_the_envs_step(task):
    env, measured = make_task(task), MeasuredStep(task)
    u = env.unwrapped
    if task.startswith('Sparse'):     # random actions never reach 1 m/s: a threshold they cross
        env.env.threshold = measured.threshold = 0.0
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=3)
    names = measured.names[::-1] + ['extra_joint']          # by name, any order, extras ignored
    order = [measured.names.index(n) for n in names[:-1]]

    def reported():
        pos = [float(u.data.qpos[measured.qpos_index[j]]) for j in order] + [0.0]
        vel = [float(u.data.qvel[measured.qvel_index[j]]) for j in order] + [0.0]
        return measured.state(names, pos, vel)
    assert np.array_equal(measured.observe(*reported()), obs)
    terminations, rewards = 0, []
    for _ in range(300):
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        x_before = float(u.data.qpos[0])
        obs, reward, terminated, truncated, _ = env.step(action)
        m_obs, m_reward, m_terminated = measured.step(x_before, *reported(), action)
        assert np.array_equal(m_obs, obs)
        assert m_reward == pytest.approx(reward, abs=1e-12) and m_terminated == terminated
        rewards.append(reward)
        if terminated or truncated:
            terminations += terminated
            obs, _ = env.reset()
    if task == 'Hopper':
        assert terminations > 0                             # the unhealthy end was compared
    assert len(set(rewards)) > 1                            # not a constant signal


def test_a_missing_joint_or_a_task_without_joint_observations_is_refused():
    measured = MeasuredStep('Hopper')
    with pytest.raises(ValueError, match='no position and velocity of foot_joint'):
        measured.state(measured.names[:-1], [0.0] * 5, [0.0] * 5)
    with pytest.raises(ValueError, match='NaN'):
        measured.state(measured.names, [np.nan] * 6, [0.0] * 6)
    with pytest.raises(ValueError, match='Hopper, Walker2d, HalfCheetah'):
        MeasuredStep('Ant')
