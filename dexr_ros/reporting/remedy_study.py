"""The remedy study's rule (issue 46, docs/maze-diagnosis.md "The remedy study"), applied to a
kept diagnosis JSON: which remedies pass at beta 10000, and the winner.

    python -m dexr_ros.reporting.remedy_study docs/results/data/maze-diagnosis/remedy-study.json

The rule was written before the runs; this module only computes it:
1. a remedy passes when its explorer's late actor is saturated in at most half of the late
   states and points one way in at most half (seed means), and its coverage's 95% interval
   lies wholly above that of TD3's own update at the same beta;
2. the winner has the highest mean coverage among those passing; remedies whose intervals
   overlap the best one's are ordered by: on every actor before int only, then fewer parts.
"""
import argparse
import json
import re
from pathlib import Path

import numpy as np

from .diagnosis_columns import column, config_key
from .stats import bootstrap_ci, fmt_ci, one_value

LIMIT = 0.5                # saturated, one direction: at most this share of late states
STUDY_BETA = 10000.0


def _explorer(row):
    return row['phases'].get('int', row['phases'].get('all', {}))


def remedy_cells(rows, beta=STUDY_BETA):
    """{actor label ('' for TD3's own update): [rows]} of dexr at `beta`."""
    cells = {}
    for r in rows:
        if r['algorithm'] == 'dexr' and r['beta'] == beta:
            cells.setdefault(r.get('actor') or '', []).append(r)
    return cells


def _parts(label):
    """How many remedies a label combines (ActorLossConfig.label: qnorm, pen<λ>, invgrad, ln)."""
    return len(re.findall(r'(?:^|-)(?:qnorm|pen|invgrad|ln)', label))


def judge(rows, beta=STUDY_BETA):
    """[(label, numbers, passes)] in the order of the rule's table, and the winner's label
    (None when nothing passes)."""
    cells = remedy_cells(rows, beta)
    if '' not in cells:
        raise ValueError(f"no run of TD3's own update at beta {beta:g} to compare with")
    stats = {}
    for label, rs in cells.items():
        cov = [r['coverage'] for r in rs]
        stats[label] = {
            'seeds': sorted(r['seed'] for r in rs),
            'coverage': bootstrap_ci(cov),
            'saturated': float(np.mean([_explorer(r).get('actor_saturated', np.nan)
                                        for r in rs])),
            'one_direction': float(np.mean([_explorer(r).get('actor_one_direction', np.nan)
                                            for r in rs])),
            'spread': float(np.mean([_explorer(r).get('actor_spread', np.nan) for r in rs])),
            'goal_rewards': int(sum(r['goal_rewards'] for r in rs)),
        }
    base_high = stats['']['coverage'][2]
    out = []
    for label, s in sorted(stats.items(), key=lambda kv: (kv[0] != '', kv[0])):
        passes = bool(label) and s['saturated'] <= LIMIT and s['one_direction'] <= LIMIT \
            and s['coverage'][1] > base_high \
            and not one_value(s['coverage'], stats['']['coverage'])
        out.append((label, s, passes))
    passing = [(label, s) for label, s, ok in out if ok]
    if not passing:
        return out, None
    best = max(passing, key=lambda ls: ls[1]['coverage'][0])
    close = [(label, s) for label, s in passing if s['coverage'][2] >= best[1]['coverage'][1]]
    winner = min(close, key=lambda ls: ('on-int' in ls[0], _parts(ls[0]),
                                        -ls[1]['coverage'][0]))
    return out, winner[0]


def verdict_table(rows, beta=STUDY_BETA, closing='Winner by the rule'):
    """Markdown: the rule's numbers per remedy and whether it passes; the winner last (named
    by `closing`: cells judged after the study name their best, not the study's winner)."""
    out, winner = judge(rows, beta)
    lines = ['| actor update | seeds | coverage | explorer saturated | explorer one direction | '
             'explorer action spread | goal rewards (all seeds) | passes |',
             '|---|---|---|---|---|---|---|---|']
    for label, s, passes in out:
        name = label or "TD3's own (the paper's)"
        lines.append(f"| {name} | "
                     f"{' '.join(map(str, s['seeds']))} | {fmt_ci(s['coverage'], 2)} | "
                     f"{s['saturated']:.2f} | {s['one_direction']:.2f} | {s['spread']:.2f} | "
                     f"{s['goal_rewards']} | "
                     f"{'-' if not label else ('yes' if passes else 'no')} |")
    lines.append('')
    lines.append(f'{closing}: **{winner}**.' if winner else f'{closing}: none passes.')
    return '\n'.join(lines) + '\n'


# What separates an explorer that froze from one that moves (issue 46): the per-run range of
# each candidate measure in the cells that froze (TD3's own update at beta 10000, and qnorm
# alone, which does not change it) against the cells that move (every other cell: dexr at
# beta 1, which the issue names as moving, and each remedy); a measure separates them where
# the two ranges do not meet.
FROZEN = ('dexr-disagreement-b10000', 'dexr-disagreement-b10000-qnorm')
CANDIDATES = ('saturated', 'one_direction', 'slope', 'spread', 'late_new_cells', 'at_bounds',
              'near_wall')


def separation_table(rows, frozen=FROZEN):
    """Markdown: per candidate measure, its range over the runs of the frozen cells and of
    the moving ones, and whether the ranges are apart."""
    groups = {'frozen': [r for r in rows if config_key(r) in frozen],
              'moving': [r for r in rows if config_key(r) not in frozen]}
    if not all(groups.values()):
        raise ValueError(f'separation needs runs of both kinds; frozen cells: {frozen}')
    lines = [f"| measure | frozen: {len(groups['frozen'])} runs | moving: "
             f"{len(groups['moving'])} runs | separates them? |", '|---|---|---|---|']
    for candidate in CANDIDATES:
        name, get, digits = column(candidate)
        ranges = {}
        for kind, rs in groups.items():
            values = [float(get(r)) for r in rs]
            # compared as shown: ranges that meet at the table's precision are not apart
            values = [round(v, digits) for v in values if np.isfinite(v)]
            ranges[kind] = (min(values), max(values))
        (flo, fhi), (mlo, mhi) = ranges['frozen'], ranges['moving']
        apart = fhi < mlo or mhi < flo
        lines.append(f'| {name} | {flo:.{digits}f} to {fhi:.{digits}f} | {mlo:.{digits}f} to '
                     f"{mhi:.{digits}f} | {'yes' if apart else 'no'} |")
    return '\n'.join(lines) + '\n'


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.reporting.remedy_study',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('diagnosis', help='a diagnosis.json of the remedy study (maze_diagnosis)')
    p.add_argument('--beta', type=float, default=STUDY_BETA)
    args = p.parse_args(argv)
    print(verdict_table(json.loads(Path(args.diagnosis).read_text()), args.beta), end='')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
