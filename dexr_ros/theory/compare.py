"""Compare DEXR-LSVI-UCB with LSVI-UCB on the RiverSwim-like chain; plot and summarise.

    python -m dexr_ros.lsvi_compare [--episodes 1500] [--seeds 5] [--p 1 0.5 0.2] [--out DIR]

Writes <out>/lsvi_chain.png (suboptimality V*(s1) - V^pi(s1) of the exploitation policy per
episode, and the cumulative regret of the executed two-phase policy, both computed exactly)
and <out>/lsvi_summary.md. p = 1 is LSVI-UCB (Jin et al. 2020).
"""
import argparse
import sys
from pathlib import Path

import numpy as np

from .linear_mdp import optimal_values, policy_value, river_swim, two_phase_value
from .lsvi_ucb import DexrLsviUcb


def run(mdp, p, beta, episodes, seed, update):
    _, V = optimal_values(mdp)
    v_star = V[0, mdp.s1]
    agent = DexrLsviUcb(mdp, p=p, beta=beta, update=update, seed=seed)
    subopt, regret = np.zeros(episodes), np.zeros(episodes)
    for k in range(episodes):
        ext, opt = agent.greedy_actions(), agent.greedy_actions('optimistic')
        # The executed policy of this episode, in expectation over L ~ Geom(p).
        regret[k] = v_star - two_phase_value(mdp, ext, opt, p)
        agent.run_episode()
        subopt[k] = v_star - policy_value(mdp, agent.greedy_actions())[0, mdp.s1]
    return subopt, np.cumsum(regret)


def first_below(curve, eps):
    """First episode from which the curve stays below eps (None if it never settles)."""
    above = np.flatnonzero(curve > eps)
    if above.size == 0:
        return 0
    return None if above[-1] == curve.size - 1 else int(above[-1] + 1)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m dexr_ros.lsvi_compare',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('--episodes', type=int, default=1500)
    ap.add_argument('--seeds', type=int, nargs='+', default=list(range(5)),
                    help='one run per seed (default 0 1 2 3 4)')
    ap.add_argument('--truncation-p', '--p', dest='p', type=float, nargs='+',
                    default=[1.0, 0.5, 0.2],
                    help='truncation probabilities to compare (p = 1 is LSVI-UCB)')
    ap.add_argument('--beta', type=float, help='bonus scale (default: the horizon H)')
    ap.add_argument('--update', choices=['L0', 'every'], default='L0',
                    help="improve after L = 0 episodes (Algorithm 2) or after every episode")
    ap.add_argument('--eps', type=float, default=0.1, help='epsilon for the summary')
    ap.add_argument('--out', default='docs/lsvi')
    args = ap.parse_args(argv)
    if any(not 0 < p <= 1 for p in args.p):
        print('error: every p must be in (0, 1]', file=sys.stderr)
        return 2
    mdp = river_swim()
    beta = float(args.beta if args.beta is not None else mdp.H)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for p in args.p:
        runs = [run(mdp, p, beta, args.episodes, seed, args.update) for seed in args.seeds]
        results[p] = (np.array([r[0] for r in runs]), np.array([r[1] for r in runs]))
        print(f'p={p:g}: final suboptimality {results[p][0][:, -1].mean():.3f}, '
              f'regret {results[p][1][:, -1].mean():.1f}', flush=True)

    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(1, args.episodes + 1)
    for p, (sub, reg) in results.items():
        label = 'LSVI-UCB (p = 1)' if p == 1.0 else f'DEXR-LSVI-UCB, p = {p:g}'
        for ax, data in ((axes[0], sub), (axes[1], reg)):
            mean, sd = data.mean(0), data.std(0)
            ax.plot(x, mean, label=label)
            ax.fill_between(x, mean - sd, mean + sd, alpha=0.2)
    _, V = optimal_values(mdp)
    axes[0].set(xlabel='episode', ylabel='V*(s1) - V^pi_ext(s1)',
                title='Suboptimality of the exploitation policy')
    axes[1].set(xlabel='episode', ylabel='sum of V*(s1) - V^pi_k(s1)',
                title='Cumulative regret of the executed policy')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(f'RiverSwim chain: {mdp.n_states} states, H = {mdp.H}, V*(s1) = '
                 f'{V[0, 0]:.2f}; beta = {beta:g}, lambda = 1, {len(args.seeds)} seeds '
                 f'(mean +- sd), improvement: {args.update}')
    fig.tight_layout()
    fig.savefig(out / 'lsvi_chain.png', dpi=120)

    lines = ['| algorithm | p | final suboptimality | episodes to stay within '
             f'eps = {args.eps} | cumulative regret |', '|---|---|---|---|---|']
    for p, (sub, reg) in results.items():
        settle = [first_below(s, args.eps) for s in sub]
        settled = [s for s in settle if s is not None]
        when = (f'{np.mean(settled):.0f} ({len(settled)}/{len(settle)} seeds)'
                if settled else f'not within {args.episodes}')
        name = 'LSVI-UCB' if p == 1.0 else 'DEXR-LSVI-UCB'
        lines.append(f'| {name} | {p:g} | {sub[:, -1].mean():.3f} +- {sub[:, -1].std():.3f} | '
                     f'{when} | {reg[:, -1].mean():.1f} +- {reg[:, -1].std():.1f} |')
    cmd = 'python -m dexr_ros.lsvi_compare ' + ' '.join(argv if argv is not None
                                                         else sys.argv[1:])
    (out / 'lsvi_summary.md').write_text(f'`{cmd.strip()}`\n\n' + '\n'.join(lines) + '\n')
    print('\n'.join(lines))
    print(f'wrote {out / "lsvi_chain.png"} and {out / "lsvi_summary.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
