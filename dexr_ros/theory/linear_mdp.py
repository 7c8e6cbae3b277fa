"""Finite linear MDPs (Assumption B.1) with exact dynamic programming, for DEXR-LSVI-UCB.

A finite MDP with one-hot features phi(s, a) = e_{(s, a)} is a linear MDP (d = S * A): P(.|s,a)
= phi^T mu and r = phi^T theta with mu, theta read off the tables. Values are computed exactly
by backward induction, so suboptimality is measured, not estimated.
"""
from dataclasses import dataclass

import numpy as np


@dataclass
class LinearMDP:
    P: np.ndarray        # [S, A, S] transition probabilities (stationary)
    R: np.ndarray        # [S, A] deterministic rewards in [0, 1]
    H: int               # horizon
    s1: int = 0          # fixed initial state
    phi: np.ndarray = None   # [S, A, d] features; one-hot when None

    def __post_init__(self):
        S, A = self.R.shape
        if self.phi is None:
            self.phi = np.eye(S * A).reshape(S, A, S * A)
        if not np.allclose(self.P.sum(-1), 1.0):
            raise ValueError('each P[s, a] must sum to 1')
        if (self.R < 0).any() or (self.R > 1).any():
            raise ValueError('rewards must lie in [0, 1] (Section 3)')

    @property
    def n_states(self):
        return self.R.shape[0]

    @property
    def n_actions(self):
        return self.R.shape[1]

    @property
    def d(self):
        return self.phi.shape[-1]

    def step(self, s, a, rng):
        return float(self.R[s, a]), int(rng.choice(self.n_states, p=self.P[s, a]))


def optimal_values(mdp):
    """Q*[h, s, a] and V*[h, s] (V*[H] = 0) by backward induction, gamma = 1 (Section 3)."""
    S, A, H = mdp.n_states, mdp.n_actions, mdp.H
    Q, V = np.zeros((H, S, A)), np.zeros((H + 1, S))
    for h in range(H - 1, -1, -1):
        Q[h] = mdp.R + mdp.P @ V[h + 1]
        V[h] = Q[h].max(-1)
    return Q, V


def policy_value(mdp, actions):
    """V^pi[h, s] of a deterministic non-stationary policy actions[h, s]."""
    S, H = mdp.n_states, mdp.H
    V = np.zeros((H + 1, S))
    idx = np.arange(S)
    for h in range(H - 1, -1, -1):
        a = actions[h]
        V[h] = mdp.R[idx, a] + (mdp.P[idx, a] @ V[h + 1])
    return V


def two_phase_value(mdp, ext_actions, int_actions, p):
    """Exact value at s1 of DEXR's executed policy: ext acts until a Bernoulli(p) flag drawn
    before each step fires (L ~ Geom(p) on {0, 1, ...}), then int acts to the end."""
    S, H = mdp.n_states, mdp.H
    idx = np.arange(S)
    v_int, v_ext = np.zeros(S), np.zeros(S)
    for h in range(H - 1, -1, -1):
        a_i, a_e = int_actions[h], ext_actions[h]
        new_int = mdp.R[idx, a_i] + mdp.P[idx, a_i] @ v_int
        ext_then = mdp.R[idx, a_e] + mdp.P[idx, a_e] @ v_ext
        v_ext = p * new_int + (1 - p) * ext_then
        v_int = new_int
    return float(v_ext[mdp.s1])


def random_tabular(n_states, n_actions, horizon, seed=0):
    """A random dense tabular MDP (rewards uniform in [0, 1])."""
    rng = np.random.default_rng(seed)
    P = rng.dirichlet(np.ones(n_states), size=(n_states, n_actions))
    R = rng.uniform(0, 1, size=(n_states, n_actions))
    return LinearMDP(P, R, horizon)


def river_swim(n_states=5, horizon=12, lure=0.05, p_right=0.6):
    """RiverSwim-like chain: the big reward is at the far end, against the current.

    Action 0 (left) moves left surely and pays `lure` at state 0; action 1 (right) moves right
    with probability p_right, slips left with 0.05 and otherwise stays, and pays 1 at the last
    state. Greedy or dithering agents settle for the lure; reaching the far end takes
    persistent exploration.
    """
    S = n_states
    P = np.zeros((S, 2, S))
    R = np.zeros((S, 2))
    for s in range(S):
        P[s, 0, max(s - 1, 0)] = 1.0
        right, left = min(s + 1, S - 1), max(s - 1, 0)
        P[s, 1, right] += p_right
        P[s, 1, s] += 0.95 - p_right
        P[s, 1, left] += 0.05
    R[0, 0] = lure
    R[S - 1, 1] = 1.0
    return LinearMDP(P, R, horizon)
