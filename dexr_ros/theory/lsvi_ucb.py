"""LSVI-UCB (Jin et al. 2020) and DEXR-LSVI-UCB (paper Algorithm 2) on finite linear MDPs.

DEXR-LSVI-UCB: each episode draws L ~ Geom(p) on {0, 1, ...}; for steps h < L it acts greedily
on the exploitation Q_h = w_h^T phi (no bonus), then on the optimistic
Q^_h = clip(w^_h^T phi + beta ||phi||_{Lambda_h^-1}, 0, H) to the end. The pessimistic
Qv_h = clip(wv_h^T phi - beta' ||phi||_{Lambda_h^-1}, 0, H) is kept for analysis only.
All three are least-squares value iterations on every transition collected so far, with
Lambda_h = sum phi phi^T + lambda I. As in Algorithm 2 the policies are improved only after
episodes with L = 0 (update='L0'); update='every' improves them after every episode.
LSVI-UCB is the same learner with p = 1 (L = 0 always: always optimistic, always improved).
Lambda_h^-1 is kept up to date by Sherman-Morrison, so no episode re-inverts a matrix.
"""
import numpy as np


def theoretical_beta(d, H, T, delta=0.05, c=1.0):
    """beta = c * d * H * sqrt(log(2 d T / delta)) (Jin et al. 2020, Theorem 3.1)."""
    return c * d * H * np.sqrt(np.log(2 * d * T / delta))


class DexrLsviUcb:
    def __init__(self, mdp, p=1.0, beta=1.0, beta_pess=None, lam=1.0, update='L0', seed=0):
        if not 0.0 < p <= 1.0:
            raise ValueError(f'p must be in (0, 1], got {p}')
        if update not in ('L0', 'every'):
            raise ValueError("update must be 'L0' (Algorithm 2) or 'every'")
        self.mdp, self.p, self.beta, self.lam, self.update = mdp, p, beta, lam, update
        self.beta_pess = beta if beta_pess is None else beta_pess
        H, S, A, d = mdp.H, mdp.n_states, mdp.n_actions, mdp.d
        self.rng = np.random.default_rng(seed)
        self.lambda_inv = np.stack([np.eye(d) / lam for _ in range(H)])     # [H, d, d]
        self.data_phi = [[] for _ in range(H)]
        self.data_r = [[] for _ in range(H)]
        self.data_next = [[] for _ in range(H)]
        self.Q = np.zeros((H + 1, S, A))          # exploitation (greedy), Q[H] = 0
        self.Q_opt = np.full((H + 1, S, A), 0.0)  # optimistic
        self.Q_opt[:H] = H                        # no data yet: everything looks worth H
        self.Q_pess = np.zeros((H + 1, S, A))     # pessimistic (analysis only)
        self.L = 0
        self.episodes = 0
        self.improvements = 0

    # --- acting -----------------------------------------------------------------------------
    def begin_episode(self):
        self.L = int(self.rng.geometric(self.p)) - 1   # numpy's Geom is on {1, 2, ...}
        return self.L

    def uses_exploitation(self, h):
        return h < self.L

    def act(self, h, s):
        q = self.Q[h, s] if self.uses_exploitation(h) else self.Q_opt[h, s]
        best = np.flatnonzero(q == q.max())
        return int(self.rng.choice(best))          # ties broken at random

    def greedy_actions(self, which='exploitation'):
        Q = {'exploitation': self.Q, 'optimistic': self.Q_opt, 'pessimistic': self.Q_pess}[which]
        return Q[:self.mdp.H].argmax(-1)

    # --- learning ---------------------------------------------------------------------------
    def observe(self, h, s, a, r, s_next):
        phi = self.mdp.phi[s, a]
        M = self.lambda_inv[h]
        u = M @ phi
        M -= np.outer(u, u) / (1.0 + phi @ u)      # Sherman-Morrison: (Lambda + phi phi^T)^-1
        self.data_phi[h].append(phi)
        self.data_r[h].append(r)
        self.data_next[h].append(s_next)

    def end_episode(self):
        self.episodes += 1
        if self.L == 0 or self.update == 'every':
            self.improve()

    def improve(self):
        """Backward least-squares value iteration of all three Q functions (Algorithm 2)."""
        mdp, H = self.mdp, self.mdp.H
        phi_all = mdp.phi                                                # [S, A, d]
        for h in range(H - 1, -1, -1):
            if not self.data_phi[h]:
                continue
            Phi = np.asarray(self.data_phi[h])
            r = np.asarray(self.data_r[h])
            nxt = np.asarray(self.data_next[h])
            M = self.lambda_inv[h]
            bonus = np.sqrt(np.maximum(np.einsum('sad,de,sae->sa', phi_all, M, phi_all), 0.0))
            for Q, sign, scale in ((self.Q, 0.0, 0.0), (self.Q_opt, 1.0, self.beta),
                                   (self.Q_pess, -1.0, self.beta_pess)):
                target = r + Q[h + 1, nxt].max(-1)                        # r + max_a Q_{h+1}
                w = M @ (Phi.T @ target)
                q = phi_all @ w
                if sign != 0.0:
                    q = np.clip(q + sign * scale * bonus, 0.0, H)
                Q[h] = q
        self.improvements += 1

    def run_episode(self):
        """Collect one episode; returns (L, return)."""
        self.begin_episode()
        s, total = self.mdp.s1, 0.0
        for h in range(self.mdp.H):
            a = self.act(h, s)
            r, s_next = self.mdp.step(s, a, self.rng)
            self.observe(h, s, a, r, s_next)
            total += r
            s = s_next
        L = self.L
        self.end_episode()
        return L, total
