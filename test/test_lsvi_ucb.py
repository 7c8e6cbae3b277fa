"""DEXR-LSVI-UCB and LSVI-UCB (Algorithm 2) on small linear MDPs."""
import numpy as np
import pytest

from dexr_ros.theory.linear_mdp import (optimal_values, policy_value, random_tabular, river_swim,
                                      two_phase_value)
from dexr_ros.theory.lsvi_ucb import DexrLsviUcb, theoretical_beta


def visited(agent):
    """(h, s, a) triples in the agent's data."""
    A = agent.mdp.n_actions
    out = set()
    for h, phis in enumerate(agent.data_phi):
        for phi in phis:
            i = int(np.argmax(phi))
            out.add((h, i // A, i % A))
    return out


def test_optimistic_q_upper_bounds_q_star_with_the_theoretical_beta():
    mdp = random_tabular(3, 2, 3, seed=0)
    q_star, _ = optimal_values(mdp)
    episodes = 200
    beta = theoretical_beta(mdp.d, mdp.H, T=episodes * mdp.H)
    agent = DexrLsviUcb(mdp, p=1.0, beta=beta, seed=0)
    for _ in range(episodes):
        agent.run_episode()
    pairs = visited(agent)
    assert len(pairs) > 10
    assert all(agent.Q_opt[h, s, a] >= q_star[h, s, a] - 1e-9 for h, s, a in pairs)
    assert all(agent.Q_pess[h, s, a] <= q_star[h, s, a] + 1e-9 for h, s, a in pairs)


def test_without_a_bonus_the_upper_bound_fails():
    # The check above can fail: with beta = 0 the "optimistic" Q is a plain estimate, and the
    # lambda-shrunk regression falls below Q* on visited data.
    mdp = random_tabular(3, 2, 3, seed=0)
    q_star, _ = optimal_values(mdp)
    agent = DexrLsviUcb(mdp, p=1.0, beta=0.0, seed=0)
    for _ in range(200):
        agent.run_episode()
    assert any(agent.Q_opt[h, s, a] < q_star[h, s, a] - 1e-3 for h, s, a in visited(agent))


@pytest.mark.parametrize('p', [1.0, 0.5])
def test_reaches_an_epsilon_optimal_exploitation_policy(p):
    mdp = river_swim(n_states=4, horizon=8)
    _, v_star = optimal_values(mdp)
    agent = DexrLsviUcb(mdp, p=p, beta=mdp.H, seed=1)
    for _ in range(600):
        agent.run_episode()
    gap = v_star[0, 0] - policy_value(mdp, agent.greedy_actions())[0, 0]
    assert gap < 0.05 * v_star[0, 0], gap


def test_first_phase_length_is_geometric_and_follows_the_exploitation_q():
    mdp = river_swim(n_states=4, horizon=8)
    p = 0.3
    agent = DexrLsviUcb(mdp, p=p, beta=mdp.H, seed=2)
    lengths = []
    for k in range(2000):
        L = agent.begin_episode()
        lengths.append(L)
        s = mdp.s1
        for h in range(mdp.H):
            a = agent.act(h, s)
            q = agent.Q[h, s] if h < L else agent.Q_opt[h, s]
            assert q[a] == q.max()                       # greedy on the right Q
            assert agent.uses_exploitation(h) == (h < L)
            r, s_next = mdp.step(s, a, agent.rng)
            agent.observe(h, s, a, r, s_next)
            s = s_next
        agent.end_episode()
    lengths = np.array(lengths)
    n = lengths.size
    assert abs((lengths == 0).mean() - p) < 4 * np.sqrt(p * (1 - p) / n)
    assert abs(lengths.mean() - (1 - p) / p) < 4 * np.sqrt(1 - p) / p / np.sqrt(n)
    # Algorithm 2 improves the policies only after episodes with L = 0.
    assert agent.improvements == int((lengths == 0).sum())


def test_sherman_morrison_matches_a_direct_inverse():
    mdp = random_tabular(4, 3, 2, seed=3)
    agent = DexrLsviUcb(mdp, p=1.0, beta=1.0, lam=0.5, seed=0)
    for _ in range(50):
        agent.run_episode()
    for h in range(mdp.H):
        Phi = np.asarray(agent.data_phi[h])
        direct = np.linalg.inv(Phi.T @ Phi + 0.5 * np.eye(mdp.d))
        np.testing.assert_allclose(agent.lambda_inv[h], direct, atol=1e-9)


def test_two_phase_value_interpolates_between_its_policies():
    mdp = river_swim()
    good = optimal_values(mdp)[0].argmax(-1)
    bad = np.zeros_like(good)
    v_good = policy_value(mdp, good)[0, 0]
    v_bad = policy_value(mdp, bad)[0, 0]
    assert two_phase_value(mdp, good, bad, 1.0) == pytest.approx(v_bad)   # L = 0 always
    assert two_phase_value(mdp, good, bad, 1e-12) == pytest.approx(v_good)
    assert v_bad < two_phase_value(mdp, good, bad, 0.3) < v_good
