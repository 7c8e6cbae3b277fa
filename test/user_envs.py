"""Envs of a user's own, for the <module>:<callable> task tests (importable from test/)."""
import gymnasium as gym
import numpy as np


class Drift(gym.Env):
    """A point on a line pushed by actions in [0, 2] (asymmetric bounds); reward -|x|. With
    `length`, every episode ends (terminates) after that many steps."""
    observation_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float32)
    action_space = gym.spaces.Box(0.0, 2.0, (1,), np.float32)

    def __init__(self, length=None):
        self.length = length

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-2, 2)), 0
        return np.array([self.x, 0.0]), {}

    def step(self, action):
        self.last_action = float(action[0])
        self.x = float(np.clip(self.x + 0.2 * (self.last_action - 1.0), -10, 10))
        self.t += 1
        ended = self.length is not None and self.t >= self.length
        return np.array([self.x, self.t / 50]), -abs(self.x), ended, False, {}


def make_drift():
    return Drift()


def make_falling_drift():
    """Episodes of 20 steps, as where the agent falls (Hopper, Walker2d)."""
    return Drift(length=20)


def make_long_drift():
    """Episodes of the full horizon (1000 steps)."""
    return Drift(length=1000)


def make_dict_env():
    env = Drift()
    env.observation_space = gym.spaces.Dict({'x': gym.spaces.Box(-1, 1, (1,))})
    return env
