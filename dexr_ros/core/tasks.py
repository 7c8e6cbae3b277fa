"""The paper's tasks behind one registry of ids, each a gymnasium env (A.2, A.3).

PointMaze (A.2): the goal is hidden (the observation is position and velocity only), the reward
is 1 on reaching the goal (within 0.45 of its centre, gymnasium-robotics' success radius) and
the episode then terminates; horizon 1000; fixed start (r) and goal (g) cells, the start
jittered by gymnasium-robotics' usual +-0.25 cell noise. Maps, row 0 at the top:

- Medium-UMaze: a 5x5 room split by a wall from the left; start bottom-left, goal top-left.
- Large-UMaze: the same U at 7x7 with 3-cell corridors.
- Medium-Maze / Large-Maze: gymnasium-robotics' MEDIUM_MAZE / LARGE_MAZE (the D4RL maze2d
  maps), start (1, 1), goal (1, 6) and (5, 10) (row, column). Not D4RL's far corners (6, 6)
  and (7, 10): a constant push toward the bottom right slides along the walls into those in
  2 of 3 episodes, which makes them no test of exploration. With these goals no constant
  action in 16 directions reaches the goal (test_tasks checks 8).

Sparse locomotion (A.3): the v5 env without its healthy reward, control cost or contact cost;
the reward is 1 on each step whose forward speed (info['x_velocity']) exceeds a threshold, and
the env still terminates when unhealthy. The paper gives no thresholds; ours (m/s) are above
what a uniformly random policy reaches in more than 1.5% of its steps, so reward arrives only
once the agent moves forward on purpose, and below the speed of a trained gait (see
SPARSE_THRESHOLDS for the measured rates).
"""
import functools
import sys
import warnings
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from .config import (PAPER_TRUNCATION, paper_start_steps,  # noqa: F401 (re-exported)
                     paper_truncation)

R, G = 'r', 'g'
MAZES = {
    'MediumUMaze': [
        [1, 1, 1, 1, 1, 1, 1],
        [1, G, 0, 0, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 1],
        [1, 1, 1, 1, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 1],
        [1, R, 0, 0, 0, 0, 1],
        [1, 1, 1, 1, 1, 1, 1]],
    'LargeUMaze': [
        [1, 1, 1, 1, 1, 1, 1, 1, 1],
        [1, G, 0, 0, 0, 0, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 0, 0, 1],
        [1, 1, 1, 1, 1, 1, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 0, 0, 1],
        [1, 0, 0, 0, 0, 0, 0, 0, 1],
        [1, R, 0, 0, 0, 0, 0, 0, 1],
        [1, 1, 1, 1, 1, 1, 1, 1, 1]],
    'MediumMaze': [
        [1, 1, 1, 1, 1, 1, 1, 1],
        [1, R, 0, 1, 1, 0, G, 1],
        [1, 0, 0, 1, 0, 0, 0, 1],
        [1, 1, 0, 0, 0, 1, 1, 1],
        [1, 0, 0, 1, 0, 0, 0, 1],
        [1, 0, 1, 0, 0, 1, 0, 1],
        [1, 0, 0, 0, 1, 0, 0, 1],
        [1, 1, 1, 1, 1, 1, 1, 1]],
    'LargeMaze': [
        [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1],
        [1, R, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1],
        [1, 0, 1, 1, 0, 1, 0, 1, 0, 1, 0, 1],
        [1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1],
        [1, 0, 1, 1, 1, 1, 0, 1, 1, 1, 0, 1],
        [1, 0, 0, 1, 0, 1, 0, 0, 0, 0, G, 1],
        [1, 1, 0, 1, 0, 1, 0, 1, 0, 1, 1, 1],
        [1, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1],
        [1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1]],
}

LOCOMOTION = ('Hopper', 'Walker2d', 'HalfCheetah', 'Ant', 'Humanoid')
# Forward speed (m/s) a step must exceed to pay 1. A uniformly random policy exceeds them in
# 1.4% (Hopper), 0% (Walker2d), 0.03% (HalfCheetah), 0.4% (Ant) and 0% (Humanoid) of 4000
# steps (seed 0): reward is rare until the agent moves forward on purpose, while a walking or
# running gait (Hopper/Walker2d ~1-3 m/s, HalfCheetah 5+, Ant 2-5 once trained) clears them.
SPARSE_THRESHOLDS = {'Hopper': 1.0, 'Walker2d': 1.0, 'HalfCheetah': 2.0, 'Ant': 2.0,
                     'Humanoid': 1.0}
HORIZON = 1000
# The largest |reward| of one step a transition may carry (issue 42): a host can lie about its
# own actor, but not with a value no step of the task can give. Sparse tasks pay 0 or 1 (A.2,
# A.3). A dense v5 locomotion step pays a healthy bonus (<= 5) plus a weight (<= 1.25) times
# the forward speed, less control and contact costs; no body reaches 100 m/s, so 1000 keeps a
# wide margin. gym:/factory tasks: their own finite reward_range, else the learner's
# max_abs_reward parameter, which defaults to EXTERNAL_REWARD_BOUND.
SPARSE_REWARD_BOUND = 1.0
DENSE_REWARD_BOUND = 1000.0
EXTERNAL_REWARD_BOUND = 1e6


class HiddenGoalPointMaze(gym.ObservationWrapper):
    """PointMaze observing position and velocity only; success stays in info.

    The goal is pinned to the centre of its cell at every reset: gymnasium-robotics adds up
    to 0.25 cell of uniform noise per axis to the goal as well as to the start, and the paper
    varies only the start (A.2).
    """

    def __init__(self, env):
        super().__init__(env)
        self.observation_space = env.observation_space['observation']

    def reset(self, **kwargs):
        obs, info = self.env.reset(**kwargs)
        maze_env = self.env.unwrapped
        maze_env.goal = maze_env.maze.unique_goal_locations[0].copy()
        maze_env.update_target_site_pos()
        return self.observation(obs), info

    def observation(self, obs):
        return obs['observation'].astype(np.float32)


class SparseForwardReward(gym.Wrapper):
    """Replace the dense locomotion reward by 1{forward speed > threshold} (A.3)."""

    def __init__(self, env, threshold):
        super().__init__(env)
        self.threshold = float(threshold)

    def step(self, action):
        obs, _, terminated, truncated, info = self.env.step(action)
        reward = float(info['x_velocity'] > self.threshold)
        return obs, reward, terminated, truncated, info


class Float32Observation(gym.ObservationWrapper):
    def __init__(self, env):
        super().__init__(env)
        space = env.observation_space
        self.observation_space = gym.spaces.Box(space.low.astype(np.float32),
                                                space.high.astype(np.float32), dtype=np.float32)

    def observation(self, obs):
        return np.asarray(obs, dtype=np.float32)


@dataclass(frozen=True)
class TaskInfo:
    task_id: str
    family: str            # 'PointMaze' or the locomotion body
    sparse: bool
    has_success: bool      # PointMaze reports success; locomotion has no goal
    horizon: int = HORIZON


EXTERNAL_HELP = ('a registered task, gym:<EnvId> (any gymnasium env with Box observation and '
                 'action spaces) or <module>:<callable> returning such an env')


def _is_external(task_id):
    return ':' in task_id


def _external_env(task_id):
    """The env behind gym:<EnvId> or <module>:<callable>, as gymnasium builds it."""
    kind, _, name = task_id.partition(':')
    if not name:
        raise ValueError(f'task {task_id!r}: nothing after the colon; use {EXTERNAL_HELP}')
    if kind == 'gym':
        try:
            return gym.make(name)
        except gym.error.Error as e:
            raise ValueError(f'task {task_id!r}: gymnasium cannot make {name!r} ({e})') from None
    import importlib
    try:
        factory = getattr(importlib.import_module(kind), name)
    except (ImportError, AttributeError) as e:
        raise ValueError(f'task {task_id!r}: cannot find {name} in module {kind} ({e})') from None
    env = factory()
    if not isinstance(env, gym.Env):
        raise ValueError(f'task {task_id!r}: {kind}.{name}() returned {type(env).__name__}, '
                         'not a gymnasium.Env')
    return env


def _check_spaces(task_id, env):
    obs, act = env.observation_space, env.action_space
    for what, space in (('observation', obs), ('action', act)):
        if not isinstance(space, gym.spaces.Box) or len(space.shape) != 1:
            raise ValueError(f'task {task_id!r}: its {what} space is {space}; dexr_ros trains '
                             'on flat Box observation and action spaces')
    if not (np.all(np.isfinite(act.low)) and np.all(np.isfinite(act.high))):
        raise ValueError(f'task {task_id!r}: its action space {act} has infinite bounds')


def _external_horizon(env):
    spec = getattr(env, 'spec', None)
    return int(spec.max_episode_steps) if spec and spec.max_episode_steps else HORIZON


@functools.lru_cache(maxsize=64)
def _external_info(task_id):
    env = _external_env(task_id)
    try:
        _check_spaces(task_id, env)
        return TaskInfo(task_id, 'external', sparse=False, has_success=False,
                        horizon=_external_horizon(env))
    finally:
        env.close()


def _parse(task_id):
    if _is_external(task_id):
        return _external_info(task_id)
    if task_id.startswith('PointMaze-'):
        layout = task_id[len('PointMaze-'):]
        if layout in MAZES:
            return TaskInfo(task_id, 'PointMaze', sparse=True, has_success=True)
    body = task_id[len('Sparse'):] if task_id.startswith('Sparse') else task_id
    if body in LOCOMOTION:
        return TaskInfo(task_id, body, sparse=task_id.startswith('Sparse'), has_success=False)
    raise ValueError(f'unknown task {task_id!r}; choose from {", ".join(TASK_IDS)}, or give '
                     f'{EXTERNAL_HELP}')


TASK_IDS = tuple([f'PointMaze-{m}' for m in MAZES] + list(LOCOMOTION)
                 + [f'Sparse{b}' for b in LOCOMOTION])


def task_info(task_id):
    return _parse(task_id)


def _gymnasium_robotics():
    # Its import prints a notice about its Adroit envs (not used here) to stderr every time.
    try:
        import farama_notifications
        farama_notifications.notifications.pop('gymnasium_robotics', None)
    except ImportError:
        pass
    import gymnasium_robotics
    return gymnasium_robotics


@functools.cache
def _mujoco_warnings_through_python():
    # MuJoCo prints its warnings straight to stderr: HalfCheetah-v5's model alone writes a
    # 'settotalmass is deprecated' notice for every env built (40 lines for a 20-member
    # population and its evaluation envs). As Python warnings they show once per message and
    # obey -W / PYTHONWARNINGS like any other.
    import mujoco

    def warn(message):
        try:
            warnings.warn(f'MuJoCo: {message}', RuntimeWarning, stacklevel=2)
        except Exception:       # -W error: an exception cannot cross MuJoCo's C (it aborts)
            print(f'MuJoCo warning: {message}', file=sys.stderr, flush=True)
    mujoco.set_mju_user_warning(warn)


def make_task(task_id, horizon=None, render_size=None):
    """A fresh gymnasium env for a task id (seed it with reset(seed=...)).

    `horizon` is the task's own (the paper's 1000 for ours, the env's time limit for gym:
    and factory tasks) unless a test or a smoke run asks for shorter episodes. External envs
    with asymmetric action bounds are rescaled to [-1, 1] (the agents act symmetrically).
    `render_size` (width, height): env.render() returns RGB frames of that size (MuJoCo's
    renderer; headless with MUJOCO_GL=egl or osmesa).
    """
    info = _parse(task_id)
    render = {} if render_size is None else {
        'render_mode': 'rgb_array', 'width': int(render_size[0]), 'height': int(render_size[1])}
    if render and info.family == 'external':
        raise ValueError(f'{task_id}: rendering is for the registered MuJoCo tasks')
    _mujoco_warnings_through_python()
    if info.family == 'external':
        env = _external_env(task_id)
        act = env.action_space
        if not np.allclose(act.low, -act.high):
            ones = np.ones(act.shape, np.float32)
            env = gym.wrappers.RescaleAction(env, -ones, ones)
        if horizon is not None or getattr(env, 'spec', None) is None \
                or not env.spec.max_episode_steps:
            env = gym.wrappers.TimeLimit(env, horizon or info.horizon)
        return Float32Observation(env)
    horizon = horizon or HORIZON
    if info.family == 'PointMaze':
        gym.register_envs(_gymnasium_robotics())
        env = gym.make('PointMaze_UMaze-v3', maze_map=MAZES[task_id[len('PointMaze-'):]],
                       reward_type='sparse', continuing_task=False, reset_target=False,
                       max_episode_steps=horizon, **render)
        return HiddenGoalPointMaze(env)
    if info.sparse:
        env = gym.make(f'{info.family}-v5', max_episode_steps=horizon, **render)
        return Float32Observation(SparseForwardReward(env, SPARSE_THRESHOLDS[info.family]))
    return Float32Observation(gym.make(f'{info.family}-v5', max_episode_steps=horizon, **render))


@dataclass(frozen=True)
class ValueBounds:
    """What a transition of a task may hold: |reward| <= reward, observations inside
    [obs_low, obs_high] where those are finite, |action| <= action."""
    reward: float
    obs_low: np.ndarray
    obs_high: np.ndarray
    action: np.ndarray

    def problem(self, obs, action, reward, next_obs):
        """Why a transition is implausible for the task, or None."""
        if not abs(reward) <= self.reward * (1 + 1e-6):
            return f'reward {reward:.6g} outside the task bound +-{self.reward:g}'
        if (np.abs(action) > self.action * (1 + 1e-5) + 1e-6).any():
            return f'action outside the bounds +-{np.round(self.action, 3).tolist()}'
        for what, o in (('observation', obs), ('next_observation', next_obs)):
            if (o < self.obs_low - 1e-5 * np.abs(self.obs_low) - 1e-6).any() or \
                    (o > self.obs_high + 1e-5 * np.abs(self.obs_high) + 1e-6).any():
                return f"{what} outside the task's observation space"
        return None


def _declared_reward_range(env):
    """A finite (low, high) an env declares (gymnasium 1.x dropped the attribute; envs of
    older code may still set it), else None."""
    for e in (env, getattr(env, 'unwrapped', env)):
        r = getattr(e, 'reward_range', None)
        if r is not None and len(r) == 2 and np.all(np.isfinite(np.asarray(r, float))):
            return float(r[0]), float(r[1])
    return None


def value_bounds(task_id, max_abs_reward=0.0, env=None):
    """The task's ValueBounds. `max_abs_reward` > 0 sets the reward bound (any task); 0 takes
    the task's own (SPARSE/DENSE_REWARD_BOUND, an external env's reward_range, else
    EXTERNAL_REWARD_BOUND). `env`: an env of the task the caller already has (left open);
    without one, a fresh env is made and closed."""
    info = _parse(task_id)
    own = env is None
    env = make_task(task_id) if own else env
    try:
        space, act = env.observation_space, env.action_space
        if max_abs_reward > 0:
            reward = float(max_abs_reward)
        elif info.family != 'external':
            reward = SPARSE_REWARD_BOUND if info.sparse else DENSE_REWARD_BOUND
        else:
            declared = _declared_reward_range(env)
            reward = max(map(abs, declared)) if declared else EXTERNAL_REWARD_BOUND
        return ValueBounds(reward, space.low.astype(np.float64), space.high.astype(np.float64),
                           act.high.astype(np.float32))
    finally:
        if own:
            env.close()


def task_spaces(task_id):
    """(obs_dim, act_dim, max_action) of a task, for nodes that act but do not simulate."""
    env = make_task(task_id)
    try:
        high = env.action_space.high.astype(np.float32)
        return env.observation_space.shape[0], env.action_space.shape[0], high
    finally:
        env.close()


# --- snapshots of a running episode (an in-process run resumed mid-episode) ----------------
def _physics(env):
    u = env.unwrapped
    if hasattr(u, 'point_env'):
        return [u.point_env]
    return [u] if hasattr(u, 'data') and hasattr(u, 'model') else []


def _time_limit(env):
    while env is not None:
        if isinstance(env, gym.wrappers.TimeLimit):
            return env
        env = getattr(env, 'env', None)
    return None


def _rng_owners(env):
    return [env.unwrapped, *[p for p in _physics(env) if p is not env.unwrapped]]


def env_state(env):
    """What continuing this env's episode exactly needs: MuJoCo's integration state (warm
    start included), the time-limit counter and the envs' generators. Registered MuJoCo tasks
    only; plain tensors, ints and dicts (a weights_only checkpoint loads them)."""
    import mujoco
    import torch
    physics = _physics(env)
    if not physics:
        raise ValueError(f'cannot snapshot {type(env.unwrapped).__name__} mid-episode (only '
                         'MuJoCo tasks): resume needs a checkpoint at an episode boundary')
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    states = []
    for p in physics:
        arr = np.empty(mujoco.mj_stateSize(p.model, spec))
        mujoco.mj_getState(p.model, p.data, arr, spec)
        states.append(torch.as_tensor(arr))
    limit = _time_limit(env)
    out = {'physics': states, 'elapsed': None if limit is None else limit._elapsed_steps,
           'rngs': [o.np_random.bit_generator.state for o in _rng_owners(env)]}
    if hasattr(env.unwrapped, 'goal'):
        out['goal'] = torch.as_tensor(np.asarray(env.unwrapped.goal, np.float64))
    return out


def set_env_state(env, state):
    """Put a reset env back where env_state() found it."""
    import mujoco
    spec = mujoco.mjtState.mjSTATE_INTEGRATION
    for p, arr in zip(_physics(env), state['physics']):
        mujoco.mj_setState(p.model, p.data, arr.numpy(), spec)
        mujoco.mj_forward(p.model, p.data)
    limit = _time_limit(env)
    if limit is not None and state['elapsed'] is not None:
        limit._elapsed_steps = int(state['elapsed'])
    for owner, rng in zip(_rng_owners(env), state['rngs']):
        owner.np_random.bit_generator.state = rng
    if 'goal' in state:
        env.unwrapped.goal = state['goal'].numpy().copy()
