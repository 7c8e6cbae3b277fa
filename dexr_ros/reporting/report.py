"""The evidence page: docs/results.md's tables, figures and kept CSVs, rebuilt from grid roots.

    python -m dexr_ros.report runs/evidence-td3 [more roots] [--out docs]

For every finished run it reads evaluations.csv and computes the final score (the last
evaluation) and the mean over evaluations (after the first); per cell (task, algorithm,
intrinsic, beta) it reports the mean over seeds with a 95% percentile-bootstrap interval
(10,000 resamples of the seeds, fixed generator). It copies the small per-run CSVs to
<docs>/results/data/<root name>/<task>/<variant>/s<seed>/ so the page can be redrawn without
re-running (the same command with those folders as its roots), draws learning curves with
seed bands, and writes <docs>/results/tables.md plus the claims the runs can answer. Numbers
are traceable: every row names its grid root and runs.
"""
import argparse
import re
import shutil
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from .remedy_cost import by_actor_update, remedy_cost, remedy_row
from .claims import VERDICTS, equivalence, paired_difference
from .schedule_claims import paper_schedule, schedule_figure, schedule_study, schedule_sensitivity
from .plotting import COLORS, legend, pyplot, save_figure
from .q_accuracy import q_accuracy, q_figure
from .robustness import robustness
from .runs import coverage_of, current_models, load_runs, short_schedule
from .scales import margin_for
from .settings import settings_table
from .stats import bootstrap_ci, fmt_ci

# A run's record beside the page: what the page reads as it is, the long logs gzipped (the
# page reads episodes.csv for DEXR's int share; train.csv is kept for whoever looks further).
KEPT = ('evaluations.csv', 'config.yaml', 'summary.json', 'host.json')   # host: its CPU, as it ran
KEPT_GZIPPED = ('episodes.csv', 'train.csv')


def cell_of(run, study=()):
    name = run.algorithm if run.algorithm in ('td3', 'sb3_td3') else \
        f'{run.algorithm} ({run.intrinsic}), beta {run.beta:g}'
    if run.path in study:
        name += f', p {short_schedule(run.truncation)}'
    return run.task, name + run.suffix


def cells(runs, study=()):
    """Runs by cell; a run of a study of p (`study`: their paths) by its schedule too."""
    out = defaultdict(list)
    for r in runs:
        out[cell_of(r, study)].append(r)
    return dict(sorted(out.items()))


def keep_data(root, runs, data_dir, kept=None):
    """Copy each run's small CSVs next to the page (no checkpoints, no TensorBoard), its
    long logs gzipped, into data_dir/<root's name> (or `kept`); a maze run's coverage numbers
    go in coverage.json (its visits.npz stays behind)."""
    import gzip
    import json
    root = Path(root)
    for r in runs:
        dest = Path(kept or data_dir / root.name) / r.path.relative_to(root)
        dest.mkdir(parents=True, exist_ok=True)
        for name in KEPT:
            if (r.path / name).is_file():
                shutil.copy2(r.path / name, dest / name)
        for name in KEPT_GZIPPED:
            if (r.path / f'{name}.gz').is_file():          # kept data, redrawn elsewhere
                shutil.copy2(r.path / f'{name}.gz', dest / f'{name}.gz')
            elif (r.path / name).is_file():
                # mtime 0: the same log gives the same bytes (a redraw changes nothing in git)
                with open(r.path / name, 'rb') as f, open(dest / f'{name}.gz', 'wb') as out, \
                        gzip.GzipFile(fileobj=out, mode='wb', mtime=0, filename='') as z:
                    shutil.copyfileobj(f, z)
        cov = coverage_of(r) if r.is_maze else None
        if cov is not None:
            (dest / 'coverage.json').write_text(json.dumps(
                {'share': cov[0], 'goal_hits': cov[1], 'episodes': cov[2]}))


def _host_of(run):
    """The CPU a run's records name; a run from before host records says so, and a CPU written
    into an old summary afterwards is marked as such (issue 47)."""
    if not run.cpu:
        return 'no host record (the run predates them)'
    return re.sub(r" \(added after the run: it ran on this session's host\)",
                  ' (recorded after the run)', run.cpu)


def hosts_line(runs):
    """Which CPU the runs ran on: a seed's run repeats bitwise on the same CPU model, and
    agrees only statistically on another (float reductions differ)."""
    count = defaultdict(int)
    for r in runs:
        count[_host_of(r)] += 1
    return 'Ran on: ' + '; '.join(f'{cpu} ({n} runs)' for cpu, n in sorted(count.items())) + \
        '. Same CPU model: the same numbers bit for bit; another: statistically the same.'


def table(groups, root_name):
    lines = [f'Runs: `{root_name}`. Mean over seeds with a 95% bootstrap interval; int acted: '
             "DEXR's share of the learning phase's env steps that int acted (mean over seeds).",
             hosts_line([r for rs in groups.values() for r in rs]),
             '', '| task | algorithm | n | final | mean over evaluations | int acted | '
             'final per seed |', '|---|---|---|---|---|---|---|']
    for (task, name), rs in groups.items():
        rs = sorted(rs, key=lambda r: r.seed)
        finals = [r.final_score() for r in rs]
        means = [r.mean_score() for r in rs]
        digits = 2 if rs[0].is_maze else 0     # a success rate, or a return
        per_seed = ', '.join(f's{r.seed} {f:.{digits}f}' for r, f in zip(rs, finals))
        share = '-'
        if rs[0].algorithm == 'dexr':
            shares = [r.int_share() for r in rs]
            share = f'{np.nanmean(shares):.0%}' if np.isfinite(shares).any() else '-'
        final, mean = (fmt_ci(bootstrap_ci(v), digits or 1) for v in (finals, means))
        lines.append(f'| {task} | {name} | {len(rs)} | {final} | {mean} | {share} | {per_seed} |')
    return '\n'.join(lines)


# Cells without a beta of their own (td3, SB3's TD3) or at their own (EIPO normalises its
# bonus, A.4.2): drawn beside every beta's cells, as the claims compare them.
BETALESS = ('td3', 'sb3_td3', 'eipo')
PANELS_PER_ROW = 2          # legible where the page shows the figure at its width


def panel_betas(groups, task):
    """The betas that get a panel of their own for `task` ([None]: no cell has one)."""
    return sorted({rs[0].beta for (t, _), rs in groups.items()
                   if t == task and rs[0].algorithm not in BETALESS}) or [None]


def panel_rows(groups):
    """[(task, its betas in this row)]: each task starts a row, its betas fill rows of at most
    PANELS_PER_ROW panels."""
    return [(task, betas[i:i + PANELS_PER_ROW]) for task in sorted({t for t, _ in groups})
            for betas in [panel_betas(groups, task)]
            for i in range(0, len(betas), PANELS_PER_ROW)]


def panel_cells(groups, task, beta):
    """[(cell name, runs)] drawn in the panel of `task` at `beta`."""
    return [(name, rs) for (t, name), rs in groups.items() if t == task and (
        rs[0].algorithm in BETALESS or rs[0].beta == beta)]


def _thousands(steps, _position):
    return f'{steps / 1000:g}k' if steps else '0'


def curves(groups, path, title):
    """Mean and 95% bootstrap band over seeds of each cell's evaluation curve: a row per task,
    a panel per beta (the cells without one in each), a colour per algorithm and a line style
    per variant of it (actor update, precision, ROS), the legend beside each panel."""
    plt = pyplot()
    from matplotlib.ticker import FuncFormatter
    rows = panel_rows(groups)
    cols = max(len(betas) for _, betas in rows)
    fig, axes = plt.subplots(len(rows), cols, figsize=(7.5 * cols, 3.4 * len(rows)),
                             squeeze=False, layout='constrained')
    for panels, (task, betas) in zip(axes, rows):
        for ax in panels[len(betas):]:
            ax.axis('off')
        for ax, beta in zip(panels, betas):
            seen = {}
            for name, rs in panel_cells(groups, task, beta):
                key = rs[0].score_key()
                n = min(len(r.evals.get(key, [])) for r in rs)
                if n == 0:
                    continue
                x = rs[0].evals['env_steps'][:n]
                ys = np.stack([r.evals[key][:n] for r in rs])
                cis = np.array([bootstrap_ci(ys[:, j]) for j in range(n)])
                color = COLORS.get(rs[0].algorithm, None)
                k = seen[rs[0].algorithm] = seen.get(rs[0].algorithm, -1) + 1
                # Past four variants of one algorithm, a marker tells the line styles apart.
                style, marker = ('-', '--', ':', '-.')[k % 4], ('', 'o', 's', '^')[k // 4 % 4]
                ax.plot(x, cis[:, 0], color=color, linestyle=style, marker=marker,
                        markersize=3, label=f'{name} (n={len(rs)})')
                ax.fill_between(x, cis[:, 1], cis[:, 2], color=color, alpha=0.12)
            ax.set(title=task if beta is None else f'{task}, beta {beta:g}',
                   xlabel='env steps', ylabel=key.replace('_', ' '))
            # Steps in thousands: six-digit tick labels ran into each other in a narrow panel.
            ax.xaxis.set_major_formatter(FuncFormatter(_thousands))
            if key == 'success_rate':
                ax.set_ylim(-0.05, 1.05)     # a rate, also where every seed stayed at 0
            ax.grid(alpha=0.3)
            legend(ax, fontsize=7, loc='upper left', bbox_to_anchor=(1.01, 1.0),
                   borderaxespad=0.0)
    fig.suptitle(title)
    return save_figure(fig, path, layout=False)


def td3_sanity_claim(groups):
    """Our td3 returns what SB3's TD3 does, within the equivalence margin (evidence step 1;
    reporting/claims.py's rule)."""
    ours = {t: rs for (t, name), rs in groups.items() if name == 'td3'}
    peer = {t: rs for (t, name), rs in groups.items() if name == 'sb3_td3'}
    rows = []
    for task in sorted(set(ours) & set(peer)):
        m, _, _ = bootstrap_ci([r.final_score() for r in ours[task]])
        theirs = bootstrap_ci([r.final_score() for r in peer[task]])
        # The setting's margin (reporting/scales.py), from the cells of this grid.
        margin = margin_for([r for rs in groups.values() for r in rs if not r.actor],
                            ours[task][0])
        verdict = equivalence(paired_difference(ours[task], peer[task],
                                                 lambda r: r.final_score()), margin.value, 0)
        rows.append(f'| our td3 matches stable-baselines3 TD3 on {task} (same hyperparameters) '
                    f'| - (A.1: TD3 as the backbone) | ours {m:.0f}, SB3 {fmt_ci(theirs, 0)} '
                    f'(n={len(ours[task])}, {len(peer[task])}); ours - SB3, paired by seed, '
                    f'within the {margin} | {verdict} |')
    return rows


# The claims the evidence issue asks about, and the paper figure each comes from; a claim
# without runs is reported as not run, never dropped.
CLAIMS = [
    ('our td3 matches stable-baselines3 TD3 (same hyperparameters, Hopper)', 'A.1', 'td3'),
    ("DEXR keeps its return as beta grows: its own drop from the smallest to the largest beta "
     "at most the setting's margin", 'Fig. 5, 8; Sec. 5.1', 'beta_keeps'),
    ('DEXR loses less return than Exp and DeRL as beta grows', 'Fig. 5, 8; Sec. 5.1',
     'beta_less'),
    ('DEXR is favourable or comparable to the better of Exp and TD3 (locomotion, smallest beta)',
     'Sec. 5.1, Fig. 5a', 'td3_or_exp'),
    ('DEXR solves the sparse mazes more often than td3, exp and derl (Medium/Large-UMaze)',
     'Fig. 3', 'maze'),
    ('DEXR covers more of the maze with its collected data', 'Fig. 4a', 'coverage'),
    ('DEXR returns more than EIPO on locomotion (Hopper, SparseHopper)', 'Fig. 8', 'eipo'),
    ("DEXR's Q error, abs(Q(s0, pi(s0)) - G), is smaller than DeRL's", 'Fig. 9 (left)',
     'q_size'),
    ('DeRL over-estimates its Q', 'Fig. 9 (left)', 'q_derl_over'),
    ('DEXR estimates its Q accurately (its signed error within 10% of the scale)',
     'Fig. 9 (left)', 'q_dexr_accurate'),
    ("DeRL's Bellman error is higher than DEXR's", 'Fig. 9 (right)', 'bellman'),
    ('the ROS graph learns like the in-process runner (dexr, beta 1, 3 seeds)', '-', 'ros'),
    ("DEXR is not sensitive to the truncation probability p (every schedule within the "
     "setting's margin of the paper's schedule)", 'Fig. 10', 'schedule'),
    ('DEXR returns more than Exp under every schedule of p', 'Fig. 10', 'schedule_exp'),
]


# A note quotes a cell's numbers through a reference the report fills from the data, so a
# re-run updates the sentence (issue 41): {{final GRID/TASK/CELL}} is the cell's final score,
# mean over seeds [95% interval]; mean: the mean over evaluations; cover: the coverage of the
# collected data (mazes); acted: the share of learning steps int acted (dexr); goals: a maze's
# training episodes that reached the goal, per seed; goals-ext: those the exploitation actor
# drove there with no handover (dexr: ext alone; td3: all; exp, derl: none); seeds: how many.
REFERENCE = re.compile(r'\{\{(final|mean|cover|acted|goals|goals-ext|seeds)\s+([^{}\s]+)\}\}')


def _reference_value(kind, rs):
    digits = 2 if rs[0].is_maze else 0
    if kind == 'seeds':
        return str(len(rs))
    if kind == 'final':
        return fmt_ci(bootstrap_ci([r.final_score() for r in rs]), digits)
    if kind == 'mean':
        return fmt_ci(bootstrap_ci([r.mean_score() for r in rs]), digits)
    if kind == 'cover':
        cov = [c[0] for c in map(coverage_of, rs) if c is not None]
        return fmt_ci(bootstrap_ci(cov), 2) if cov else '-'
    if kind in ('goals', 'goals-ext'):
        counts = [r.goal_episodes(by_ext=kind == 'goals-ext') for r in rs]
        counts = [c for c in counts if np.isfinite(c)]
        return fmt_ci(bootstrap_ci(counts), 0) if counts else '-'
    shares = [r.int_share() for r in rs]
    return f'{np.nanmean(shares):.0%}' if np.isfinite(shares).any() else '-'


def fill_references(note, cells_by_name):
    """The note with every {{kind GRID/TASK/CELL}} replaced by the number from the data; a
    reference to a cell the roots do not hold is refused (ValueError naming it)."""
    def fill(match):
        kind, name = match.groups()
        if name not in cells_by_name:
            raise ValueError(f'the note quotes {match.group(0)}, but no root given holds cell '
                             f'{name}')
        return _reference_value(kind, cells_by_name[name])
    filled = REFERENCE.sub(fill, note)
    if '{{' in filled:
        bad = filled[filled.index('{{'):][:60].split('}}')[0] + '}}'
        raise ValueError(f'the note has a reference the report does not know: {bad!r} '
                         '(kinds: final, mean, cover, acted, goals, goals-ext, seeds; then '
                         'GRID/TASK/CELL)')
    return filled


def cell_name(root, run):
    """GRID/TASK/CELL: how a note names the cell a run belongs to."""
    return f'{Path(root).name}/{run.path.parent.relative_to(root).as_posix()}'


def _is_remedy_key(key):
    """A verdict row of an actor remedy's runs (issue 46), tallied apart from the paper's."""
    return ':' in key or key == 'remedy_cost'


def page(sections, claim_rows, roots, note):
    done = {key for key, _ in claim_rows}
    remedy_rows = [row for key, row in claim_rows if _is_remedy_key(key)]
    rows = [row for key, row in claim_rows if not _is_remedy_key(key)]
    for claim, figure, key in CLAIMS:
        if key not in done:
            rows.append(f'| {claim} | {figure} | not run in these grids | not shown: '
                        'no runs |')
    head = ['# Evidence: the paper\'s claims, tested here', '',
            'Generated by `python -m dexr_ros.report ' + ' '.join(
                f'runs/{Path(r).name}' for r in roots)
            + ' --page docs/results.md --note docs/results/notes.md` from the run '
            'directories; each grid file is kept beside its data under '
            '`docs/results/data/<grid>/grid.yaml`, and every table row names its runs (seeds). '
            'Without the run directories, the same command with `docs/results/data/<grid>` in '
            'place of each `runs/<grid>` redraws the page from those kept CSVs. '
            'Intervals: 95% percentile bootstrap over seeds (10,000 resamples).', '']
    from .paper_claims import claims_table
    head += ['## The paper\'s claims, one by one', '',
             'Each status comes from the verdict rows below (the "decided by" column names them, '
             "at each task's largest budget); none is kept by hand.", '',
             claims_table(claim_rows), '']
    if note:
        head += [note.strip(), '']
    said = [row.rstrip(' |').rsplit('| ', 1)[-1].split(':')[0] for row in rows]
    counts = {v: said.count(v) for v in VERDICTS}
    head += ['## Claims', '', 'Verdicts: ' + ', '.join(f'{n} {v}' for v, n in counts.items())
             + ' of ' + f'{len(rows)} rows. "yes" and "no": the intervals separate (for a claim '
             'of equivalence, the difference lies inside or beyond its margin); "not shown": '
             'they do not, at the seeds run.', '',
             '| claim | paper | our result (95% interval) | holds here? |',
             '|---|---|---|---|', *rows, '']
    if remedy_rows:
        said = [row.rstrip(' |').rsplit('| ', 1)[-1].split(':')[0] for row in remedy_rows]
        head += ['### With an actor remedy (issue 46)', '',
                 'The same questions asked of the runs under an actor remedy, never pooled with '
                 "the paper's update's, and each remedy cell against the same cell under TD3's "
                 'own update. Verdicts: ' + ', '.join(f'{said.count(v)} {v}' for v in VERDICTS)
                 + f' of {len(remedy_rows)} rows.', '',
                 '| claim | paper | our result (95% interval) | holds here? |',
                 '|---|---|---|---|', *remedy_rows, '']
    return '\n'.join(head + sections)


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m dexr_ros.report',
                                 description=__doc__.split('\n\n')[0])
    ap.add_argument('roots', nargs='+', help='grid roots (runs/<grid>) to report on')
    ap.add_argument('--out', '--docs', dest='docs', default='docs',
                    help='the docs folder: results/ goes in it (default docs)')
    ap.add_argument('--page', help='also write the whole results page here '
                    '(e.g. docs/results.md)')
    ap.add_argument('--note', help='a Markdown file whose text goes under the page title '
                    '(what was run, what was not, and why)')
    args = ap.parse_args(argv)
    from . import claims as rc
    out = Path(args.docs) / 'results'
    data = out / 'data'
    sections, claims, everything, studies, grids = [], [], [], [], []
    by_cell = defaultdict(list)
    for root in map(Path, args.roots):
        runs = load_runs(root)
        for r in runs:
            by_cell[cell_name(root, r)].append(r)
        if not runs:
            print(f'error: no finished runs under {root}', file=sys.stderr)
            return 2
        # Redrawn from its own kept data (docs/results/data/<grid>), there is nothing to copy.
        if root.resolve() != (data / root.name).resolve():
            keep_data(root, runs, data)
            if (root / 'grid.yaml').is_file():
                shutil.copy2(root / 'grid.yaml', data / root.name / 'grid.yaml')
        # A study of p answers Fig. 10 alone: its cells differ from the others only in their
        # schedule, and pooling them would mix schedules in one cell.
        # (of the paper's update: a remedy's runs are asked every question apart)
        study = {r.path for r in schedule_study([r for r in runs if not r.actor])}
        groups = cells(runs, study)
        fig = curves(groups, out / f'{root.name}.png',
                     f'{root.name}\nevaluation of the exploitation actor')
        sections.append(f'## {root.name}\n\n{table(groups, root.name)}\n\n'
                        f'![{root.name}]({fig.relative_to(out)})\n')
        claims += [('td3', row) for row in td3_sanity_claim(groups)]
        studies += [r for r in runs if r.path in study]
        grids.append((root.name, runs))
        everything += [r for r in runs if r.path not in study]
        print(f'[report] {root}: {len(runs)} runs in {len(groups)} cells; wrote {fig}')
    # A cell that ran again with the model predicting s' answers for itself: its runs with
    # the s' - s model are not pooled with them (each grid's own table above keeps them).
    everything, superseded = current_models(everything)
    if superseded:
        print(f'[report] {len(superseded)} runs with the s\' - s model left out of the '
              "questions across grids: their cells ran again with the s' model")
    # The questions across grids (EIPO's cells are a grid of their own), never pooling runs
    # of one task at different budgets.
    for title, analysis in (('Robustness to beta (evidence step 2)', rc.beta_robustness),
                            ("DEXR's own drop with beta, and the better of Exp and TD3 "
                             '(Fig. 3, 5, 8; Sec. 5.1)', robustness),
                            ('Sparse navigation (evidence step 3)', rc.maze_results),
                            ('Q error and Bellman error (Fig. 9, evidence step 4)', q_accuracy),
                            ('The ROS graph beside the in-process runner (evidence step 5)',
                             rc.ros_twin),
                            ('bf16 beside fp32 (issue 11)', rc.precision_comparison)):
        # The paper's update and each actor remedy (issue 46) answer every question apart:
        # their runs are never pooled, and a remedy's rows are keyed '<remedy>:<key>'.
        for label, group in by_actor_update(everything):
            text, rows = analysis(group)
            if text.strip():
                named = f'{title}, actor update {label}' if label else title
                sections.append(f'## {named}\n\nMean over seeds with a 95% bootstrap interval '
                                f'over seeds.\n\n{text}')
                claims += [(f'{label}:{key}', remedy_row(row, label)) if label else (key, row)
                           for key, row in rows]
    # A study of p's cells under A.5's own schedule are the paper's update too (the twins of
    # a remedy's cells where no other grid ran them with the same intrinsic target).
    text, rows = remedy_cost(everything + [r for r in studies
                                           if tuple(r.truncation) == paper_schedule(r)])
    if text.strip():
        sections.append('## The actor remedy beside the paper\'s update (issue 46, rule 3)\n\n'
                        f'Mean over seeds with a 95% bootstrap interval over seeds.\n\n{text}')
        claims += rows
    everything = [r for r in everything if not r.actor]    # the figures: the paper's update
    fig = rc.beta_figure(everything, out / 'beta_robustness.png')
    if fig is not None and any(key == 'beta_mean' for key, _ in claims):
        sections.append(f'![final score against beta]({fig.relative_to(out)})\n')
    fig = q_figure(everything, out / 'q_accuracy.png')
    if fig is not None:
        sections.append(f'![Fig. 9: Q error and Bellman error]({fig.relative_to(out)})\n')
    if studies:
        text, rows = schedule_sensitivity(studies, everything)
        fig = schedule_figure(studies, everything, out / 'schedule_sensitivity.png')
        if text.strip():
            sections.append('## Sensitivity to the truncation schedule (Fig. 10)\n\nMean over '
                            f'seeds with a 95% bootstrap interval over seeds.\n\n{text}')
        if fig is not None:
            sections.append(f'![final score against the schedule]({fig.relative_to(out)})\n')
        claims += rows
    sections.insert(0, settings_table(grids))      # first: how far each grid is from the paper
    tables = ['# Evidence tables (generated by `python -m dexr_ros.report`)', '', *sections]
    if claims:
        tables += ['## Claims these runs answer', '',
                   '| claim | paper | our result (95% interval) | holds here? |',
                   '|---|---|---|---|', *[row for _, row in claims], '']
    (out / 'tables.md').write_text('\n'.join(tables))
    if args.page:
        note = Path(args.note).read_text() if args.note else ''
        try:
            note = fill_references(note, by_cell)
        except ValueError as e:
            print(f'error: {e}', file=sys.stderr)
            return 2
        # Links in the page are relative to it; the figures live under <docs>/results.
        body = [sec.replace('](', '](results/') for sec in sections]
        Path(args.page).write_text(page(body, claims, args.roots, note))
        print(f'[report] wrote {args.page}')
    print(f'[report] wrote {out / "tables.md"} and the CSVs under {data}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
