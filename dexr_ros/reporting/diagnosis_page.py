"""docs/maze-diagnosis.md, generated from its source docs/results/maze-diagnosis.src.md and the
kept diagnosis JSON (docs/results/data/maze-diagnosis/): no number on it is typed by hand.

In the source:
- `<!-- table: JSON -->...<!-- end table -->`: maze_diagnosis's summary table of that file;
- `<!-- verdicts: JSON -->...<!-- end verdicts -->`: the remedy study's rule applied to it
  (`verdicts-after`: to cells run after the study, which name their best, not a winner);
- `{{diag STEM CONFIG COLUMN}}`: a configuration's seed mean of one column (`diag-ci`: with its
  95% interval; `diag-seeds`: the seeds), STEM the JSON's name, CONFIG as config_key names it
  (td3, dexr-disagreement-b10000, exp-disagreement-b10000-x0.01, dexr-...-qnorm-pen0.01), COLUMN
  one of COLUMN_IDS;
- `{{const NAME}}`: a threshold the diagnosis or the rule uses.

    python -m dexr_ros.reporting.diagnosis_page           # rewrite the page
    python -m dexr_ros.reporting.diagnosis_page --check   # exit 1 if it is stale
"""
import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from ..core.config import PAPER_TRUNCATION
from . import maze_diagnosis, remedy_study
from .diagnosis_columns import column, config_key
from .stats import bootstrap_ci, fmt_ci

REPO = Path(__file__).resolve().parents[2]
SOURCE = REPO / 'docs' / 'results' / 'maze-diagnosis.src.md'
PAGE = REPO / 'docs' / 'maze-diagnosis.md'
DATA = REPO / 'docs' / 'results' / 'data' / 'maze-diagnosis'
CONSTANTS = {'WALL_BAND': maze_diagnosis.WALL_BAND, 'BOUND': maze_diagnosis.BOUND,
             'LATE_SHARE': maze_diagnosis.LATE_SHARE, 'TIME_WINDOW': maze_diagnosis.TIME_WINDOW,
             'HORIZON_LEFT': maze_diagnosis.HORIZON_LEFT, 'RULE_LIMIT': remedy_study.LIMIT,
             'SATURATION': maze_diagnosis.SATURATION,
             'MAZE_P': PAPER_TRUNCATION['PointMaze'][0],          # A.5: constant on the mazes
             'MAZE_EXT_STEPS': round(1 / PAPER_TRUNCATION['PointMaze'][0])}
# The source's own comments (how to edit it) stay out of the page; the blocks' markers stay.
KINDS = 'table|verdicts-after|verdicts|separation'
EDITOR_COMMENT = re.compile(rf'<!--(?! (?:{KINDS}): | end (?:{KINDS}) -->).*?-->\n?', re.S)
BLOCK = re.compile(rf'<!-- ({KINDS}): (\S+) -->\n.*?<!-- end \1 -->', re.S)
DIAG = re.compile(r'\{\{(diag|diag-ci|diag-seeds)\s+(\S+)\s+(\S+)\s+(\S+)\}\}')
CONST = re.compile(r'\{\{const\s+(\w+)\}\}')


def _rows(stem, cache):
    if stem not in cache:
        path = DATA / f'{stem}.json'
        if not path.is_file():
            raise ValueError(f'the page quotes {stem}, but {path} does not exist')
        cache[stem] = json.loads(path.read_text())
    return cache[stem]


def _diag(kind, stem, config, column_id, cache):
    rows = [r for r in _rows(stem, cache) if config_key(r) == config]
    if not rows:
        known = sorted({config_key(r) for r in _rows(stem, cache)})
        raise ValueError(f'{stem} has no configuration {config!r}; it has {known}')
    if kind == 'diag-seeds':
        return ' '.join(str(r['seed']) for r in sorted(rows, key=lambda r: r['seed']))
    _, get, digits = column(column_id)
    values = [v for v in (float(get(r)) for r in rows) if np.isfinite(v)]
    if not values:
        return '-'
    ci = bootstrap_ci(values)
    return fmt_ci(ci, digits) if kind == 'diag-ci' else f'{ci[0]:.{digits}f}'


def _block(kind, stem, cache):
    rows = _rows(stem, cache)
    body = {'table': maze_diagnosis.summary_table, 'verdicts': remedy_study.verdict_table,
            'verdicts-after': lambda rows: remedy_study.verdict_table(
                rows, closing='The best of these cells by the same rule'),
            'separation': remedy_study.separation_table}[kind](rows)
    return f'<!-- {kind}: {stem} -->\n{body}<!-- end {kind} -->'


def render(source):
    """The page from its source (ValueError naming any reference it cannot fill)."""
    cache = {}
    text = EDITOR_COMMENT.sub('', source)
    text = BLOCK.sub(lambda m: _block(m.group(1), Path(m.group(2)).stem, cache), text)
    text = DIAG.sub(lambda m: _diag(*m.groups(), cache), text)

    def const(m):
        if m.group(1) not in CONSTANTS:
            raise ValueError(f'unknown constant {m.group(1)!r}; choose from {sorted(CONSTANTS)}')
        return f'{CONSTANTS[m.group(1)]:g}'
    text = CONST.sub(const, text)
    if '{{' in text:
        bad = text[text.index('{{'):][:80].split('}}')[0] + '}}'
        raise ValueError(f'a reference the page does not know: {bad!r}')
    head = ('<!-- Generated from docs/results/maze-diagnosis.src.md by `python -m '
            'dexr_ros.reporting.diagnosis_page`: edit the source. -->\n')
    return head + text


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.reporting.diagnosis_page',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--check', action='store_true', help='exit 1 if the page is stale')
    args = p.parse_args(argv)
    try:
        page = render(SOURCE.read_text())
    except ValueError as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    if args.check:
        stale = PAGE.read_text() != page
        if stale:
            print(f'{PAGE} is stale: run python -m dexr_ros.reporting.diagnosis_page',
                  file=sys.stderr)
        return int(stale)
    PAGE.write_text(page)
    print(f'wrote {PAGE}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
