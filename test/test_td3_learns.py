"""TD3 improves its return on a small task within a test-sized budget (seeded)."""
import gymnasium as gym
import numpy as np
import torch

from dexr_ros.core.config import TD3Config
from dexr_ros.core.replay import ReplayBuffer
from dexr_ros.core.td3 import TD3Agent


class PointToOrigin(gym.Env):
    """1-D point: x' = clip(x + 0.2 a); reward -|x'|; 30 steps from x0 ~ U(+-1)."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.x = self.np_random.uniform(-1, 1, 1).astype(np.float32)
        self.t = 0
        return self.x.copy(), {}

    def step(self, action):
        self.x = np.clip(self.x + 0.2 * np.asarray(action, np.float32), -1, 1)
        self.t += 1
        return self.x.copy(), -float(abs(self.x[0])), False, self.t >= 30, {}


def greedy_return(agent, episodes=10):
    env, total = PointToOrigin(), 0.0
    for i in range(episodes):
        obs, _ = env.reset(seed=1000 + i)
        done = False
        while not done:
            obs, r, term, trunc, _ = env.step(agent.act(obs))
            total += r
            done = term or trunc
    return total / episodes


def test_td3_improves_return():
    torch.manual_seed(0)
    env = PointToOrigin()
    env.action_space.seed(0)
    agent = TD3Agent(1, 1, np.ones(1, np.float32), TD3Config(hidden=(32, 32), batch_size=64))
    buf = ReplayBuffer(1, 1, capacity=10_000, seed=0)
    gen = torch.Generator().manual_seed(0)
    before = greedy_return(agent)
    obs, _ = env.reset(seed=0)
    for t in range(1500):
        action = env.action_space.sample() if t < 300 else agent.act(obs, 0.1, gen)
        nxt, r, term, trunc, _ = env.step(action)
        buf.add(obs, action, r, nxt, term, 0)
        obs = env.reset()[0] if term or trunc else nxt
        if t >= 300:
            batch = buf.sample(64)
            agent.update(batch, batch.reward)
    after = greedy_return(agent)
    # Moving straight to 0 scores about -2.3; doing nothing about -15.
    print(f'greedy return before {before:.2f}, after {after:.2f}')
    assert after > before + 3.0 and after > -5.0, (before, after)

