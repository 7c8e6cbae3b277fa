"""Each task's own scale (issue 47): what an equivalence margin and a relative error are shares
of, so that no margin collapses where a reference cell scores near zero.

A setting is a task at one budget and one network size (runs of other grids are never pooled).
Its return scale is the best mean final return any cell of that setting reached: the mean over
seeds of each cell (algorithm, intrinsic model, beta, schedule, how it was trained) among the
in-process fp32 runs given, and the largest of those. A return margin is RETURN_SHARE of it; a
success rate (the mazes, in [0, 1] already) has the absolute SUCCESS_MARGIN.
"""
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

# A success rate within 0.2 (one evaluation episode in five); a return within 10% of the best
# mean final return any cell reached on the setting.
SUCCESS_MARGIN = 0.2
RETURN_SHARE = 0.1


def budget(run):
    steps = run.evals.get('env_steps')
    return int(steps.max()) if steps is not None and len(steps) else 0


def setting(run):
    """'Hopper, 30k steps, (64, 64) nets': what the tables and claims name a cell by."""
    return f'{run.task}, {budget(run) // 1000}k steps, ({", ".join(map(str, run.hidden))}) nets'


def plain(run):
    return not run.via_ros and run.precision == 'fp32'


def cell_label(run):
    """'dexr, beta 10' ('td3' for a cell without beta), with how it was trained and its
    schedule of p where it is not the grid's."""
    name = run.algorithm if run.algorithm in ('td3', 'sb3_td3') else \
        f'{run.algorithm}, beta {run.beta:g}'
    return name + run.suffix


def best_cell(runs, like, score=lambda r: r.final_score()):
    """(value, cell label, seeds) of the best mean `score` over the cells of `like`'s setting
    among the in-process fp32 `runs`; (nan, '', 0) if none scored."""
    cells = defaultdict(list)
    for r in runs:
        if plain(r) and setting(r) == setting(like):
            cells[cell_label(r), r.intrinsic, r.truncation].append(score(r))
    means = [(float(np.nanmean(v)), label, len(v)) for (label, _, _), v in sorted(cells.items())
             if np.isfinite(v).any()]
    return max(means, key=lambda m: m[0]) if means else (float('nan'), '', 0)


@dataclass(frozen=True)
class Margin:
    value: float        # +-value; NaN where the setting has no positive scale
    said: str           # how it was made, for the row that uses it

    def __str__(self):
        return self.said


def margin_for(runs, like, digits=0):
    """The equivalence margin of `like`'s setting: SUCCESS_MARGIN on a maze, else RETURN_SHARE
    of the best mean final return any cell of the setting reached among `runs` (none if that is
    not positive: a share of a scale near zero would test nothing)."""
    if like.is_maze:
        return Margin(SUCCESS_MARGIN, f'margin +-{SUCCESS_MARGIN:.2f}, absolute (success rate)')
    best, label, n = best_cell(runs, like)
    if not (np.isfinite(best) and best > 0):
        return Margin(float('nan'), f'no margin: no cell of {setting(like)} has a positive '
                                    'mean final return')
    value = RETURN_SHARE * best
    return Margin(value, f'margin +-{value:.{digits}f} = {RETURN_SHARE:.0%} of '
                         f'{best:.{digits}f}, the best mean final return of any cell of the '
                         f'setting ({label}, n = {n})')
