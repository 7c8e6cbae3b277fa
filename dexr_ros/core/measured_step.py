"""A task's observation, reward and termination from the joint state a robot reported.

Training through standard topics (a robot, or the MuJoCo stand-in, on sensor_msgs/JointState
and a command topic) needs what env.step computes, but from a state measured elsewhere. This
keeps one source of truth: the task's own gymnasium v5 env is put into the reported state
(set_state, which runs MuJoCo's forward pass) and asked its own functions: `_get_obs()`,
`_get_rew(x_velocity, action)` and `is_healthy`, with x_velocity from the root's x before and
after the step over the env's control period, exactly as the env's step() does; the sparse
tasks' reward is the same 1{x_velocity > threshold} as core.tasks.SparseForwardReward (A.3).
Tasks: Hopper, Walker2d, HalfCheetah, dense and Sparse (every joint one degree of freedom, the
observation made of joint positions and velocities only, as deployment.layout checks).
"""
import numpy as np

from .tasks import SPARSE_THRESHOLDS, make_task, task_info

MEASURABLE = ('Hopper', 'Walker2d', 'HalfCheetah')


class MeasuredStep:
    def __init__(self, task_id, horizon=None):
        import mujoco
        info = task_info(task_id)
        if info.family not in MEASURABLE:
            raise ValueError(f'{task_id}: training from joint states knows '
                             f'{", ".join(MEASURABLE)} (dense and Sparse); other tasks observe '
                             'more than joint positions and velocities')
        self.env = make_task(task_id, horizon)
        self.u = self.env.unwrapped
        m = self.u.model
        self.names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)]
        self.qpos_index, self.qvel_index = m.jnt_qposadr.copy(), m.jnt_dofadr.copy()
        self.nq, self.nv = m.nq, m.nv
        self.threshold = SPARSE_THRESHOLDS[info.family] if info.sparse else None
        self.horizon = self.env.spec.max_episode_steps

    def state(self, names, positions, velocities):
        """(qpos, qvel) in the model's order from a JointState's lists (by joint name; extra
        joints ignored). Raises ValueError for a missing joint or a non-finite value."""
        index = {n: i for i, n in enumerate(names)}
        qpos, qvel = np.empty(self.nq), np.empty(self.nv)
        for j, name in enumerate(self.names):
            i = index.get(name)
            if i is None or i >= len(positions) or i >= len(velocities):
                raise ValueError(f'joint_states has no position and velocity of {name}')
            qpos[self.qpos_index[j]], qvel[self.qvel_index[j]] = positions[i], velocities[i]
        if not (np.isfinite(qpos).all() and np.isfinite(qvel).all()):
            raise ValueError('joint_states holds NaN or inf')
        return qpos, qvel

    def observe(self, qpos, qvel):
        """The observation the env gives in that state (float32, as the runner's)."""
        self.u.set_state(qpos, qvel)
        return np.asarray(self.u._get_obs(), np.float32)

    def step(self, x_before, qpos, qvel, action):
        """(next observation, reward, terminated) of a step that started with the root at
        `x_before` and ended in (qpos, qvel) under `action`: what the env's step() returns."""
        obs = self.observe(qpos, qvel)
        x_velocity = (qpos[0] - x_before) / self.u.dt
        reward, _ = self.u._get_rew(x_velocity, np.asarray(action))
        if self.threshold is not None:
            reward = float(x_velocity > self.threshold)
        terminated = bool(getattr(self.u, '_terminate_when_unhealthy', False)
                          and not self.u.is_healthy)
        return obs, float(reward), terminated

    def close(self):
        self.env.close()
