"""Deterministic rollouts of the exploitation actor, with its Q estimate against what happened."""
import numpy as np

# Evaluation episodes draw their resets from seeds of their own, away from the run's: episode i
# of a run with seed s resets with eval_seed(s) + i (the runner, the learner node, EIPO, SB3).
EVAL_SEED_OFFSET = 10_000


def eval_seed(run_seed):
    return EVAL_SEED_OFFSET + int(run_seed)


def evaluate_members(envs, act, q_value, episodes, gamma, seeds):
    """Roll out K members' exploitation actors without noise, episode i of every member at
    once (one batched actor pass per step); returns one dict of means per member.

    act(obs [K, o]) -> [K, a]; q_value(obs [K, 1, o], action [K, 1, a]) -> [K, 1] is
    min(Q1, Q2) at (s0, pi(s0)); discounted_return is what the episode then returned,
    discounted by gamma: their gap is Figure 9's over-estimation.
    """
    k = len(envs)
    returns, discounted, lengths = (np.zeros((k, episodes)) for _ in range(3))
    successes, q0 = np.zeros((k, episodes), bool), np.zeros((k, episodes))
    for i in range(episodes):
        obs = np.stack([env.reset(seed=s + i)[0] for env, s in zip(envs, seeds)])
        action = act(obs)
        q0[:, i] = np.asarray(q_value(obs[:, None], action[:, None]), np.float64).reshape(k)
        active, discount = np.ones(k, bool), np.ones(k)
        while active.any():
            for m in np.flatnonzero(active):
                o, reward, terminated, truncated, info = envs[m].step(action[m])
                obs[m] = o
                returns[m, i] += reward
                discounted[m, i] += discount[m] * reward
                discount[m] *= gamma
                lengths[m, i] += 1
                successes[m, i] |= bool(info.get('success', False))
                if terminated or truncated:
                    active[m] = False
            if active.any():
                action = act(obs)
    return [{'mean_return': float(returns[m].mean()), 'std_return': float(returns[m].std()),
             'success_rate': float(successes[m].mean()), 'mean_length': float(lengths[m].mean()),
             'q_estimate': float(q0[m].mean()), 'discounted_return': float(discounted[m].mean()),
             'episodes': episodes} for m in range(k)]


def evaluate(env, agent, episodes, gamma, seed):
    """One agent's evaluation (agent.act, agent.q_value): evaluate_members with K = 1."""
    def q_value(obs, action):
        return np.asarray(agent.q_value(obs[0], action[0]), np.float64)[None]
    return evaluate_members([env], lambda obs: agent.act(obs[0])[None], q_value, episodes,
                            gamma, [seed])[0]
