"""Deterministic rollouts of the exploitation actor, with its Q estimate against what happened."""
import numpy as np


def evaluate(env, agent, episodes, gamma, seed):
    """Roll out agent.actor without noise; returns means over episodes.

    q_estimate is min(Q1, Q2) at (s0, pi(s0)); discounted_return is what the episode then
    returned, discounted by gamma: their gap is Figure 9's over-estimation.
    """
    returns, discounted, lengths, successes, q0 = [], [], [], [], []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        action = agent.act(obs)
        q0.append(float(agent.q_value(obs[None], action[None])[0]))
        total, disc, discount, steps, success = 0.0, 0.0, 1.0, 0, False
        while True:
            obs, reward, terminated, truncated, info = env.step(action)
            total += reward
            disc += discount * reward
            discount *= gamma
            steps += 1
            success = success or bool(info.get('success', False))
            if terminated or truncated:
                break
            action = agent.act(obs)
        returns.append(total)
        discounted.append(disc)
        lengths.append(steps)
        successes.append(success)
    return {'mean_return': float(np.mean(returns)), 'std_return': float(np.std(returns)),
            'success_rate': float(np.mean(successes)), 'mean_length': float(np.mean(lengths)),
            'q_estimate': float(np.mean(q0)), 'discounted_return': float(np.mean(discounted)),
            'episodes': episodes}


