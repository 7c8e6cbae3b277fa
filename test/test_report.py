"""The evidence report: bootstrap intervals, tables, the TD3 sanity claim and kept CSVs."""
import csv
import json

import numpy as np
import yaml

from dexr_ros import report


def test_bootstrap_interval_brackets_the_mean_and_narrows_with_seeds():
    rng = np.random.default_rng(1)
    few, many = rng.normal(100, 20, 5), rng.normal(100, 20, 80)
    m, lo, hi = report.bootstrap_ci(few)
    assert lo < m < hi and m == few.mean()
    m2, lo2, hi2 = report.bootstrap_ci(many)
    assert hi2 - lo2 < hi - lo
    assert report.bootstrap_ci([3.0, 3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert np.isnan(report.bootstrap_ci([float('nan')])[0])


def _fake_run(root, algorithm, seed, finals):
    path = root / 'Hopper' / algorithm / f's{seed}'
    path.mkdir(parents=True)
    cfg = {'task': 'Hopper', 'seed': seed,
           'agent': {'algorithm': 'td3', 'beta': 0.0, 'intrinsic': {'model': 'disagreement'}},
           'truncation': {'truncation_p': 0.01, 'truncation_p_final': 0.01,
                          'truncation_decay': 1.0}}
    (path / 'config.yaml').write_text(yaml.safe_dump(cfg))
    (path / 'summary.json').write_text(json.dumps({'algorithm': algorithm, 'seed': seed}))
    with open(path / 'evaluations.csv', 'w', newline='') as f:
        w = csv.writer(f)
        w.writerow(['env_steps', 'mean_return', 'success_rate'])
        for i, v in enumerate(finals):
            w.writerow([(i + 1) * 5000, v, 'nan'])
    (path / 'checkpoint.pt').write_bytes(b'not kept')


def test_report_tables_claim_and_kept_data(tmp_path):
    root = tmp_path / 'evidence-td3'
    for s in range(5):
        _fake_run(root, 'td3', s, [100, 1000 + 10 * s])          # ours: ~1020
        _fake_run(root, 'sb3_td3', s, [100, 1000 + 20 * s])      # peer: 1000..1080
    docs = tmp_path / 'docs'
    assert report.main([str(root), '--docs', str(docs)]) == 0
    page = (docs / 'results' / 'tables.md').read_text()
    assert '| Hopper | td3 | 5 | 1020.0 [' in page and '| Hopper | sb3_td3 | 5 | 1040.0 [' in page
    assert 'our td3 matches stable-baselines3 TD3 on Hopper' in page and '| yes:' in page
    kept = docs / 'results' / 'data' / 'evidence-td3' / 'Hopper' / 'td3' / 's0'
    assert (kept / 'evaluations.csv').is_file() and not (kept / 'checkpoint.pt').exists()
    assert (docs / 'results' / 'evidence-td3.png').stat().st_size > 1000
    # The whole page: the claims the runs answer, and the ones they do not, said plainly.
    report.main([str(root), '--docs', str(docs), '--page', str(docs / 'results.md')])
    text = (docs / 'results.md').read_text()
    assert '| our td3 matches stable-baselines3 TD3 on Hopper' in text
    assert 'DEXR keeps its return as beta grows' in text and 'inconclusive: no runs' in text
    assert '](results/evidence-td3.png)' in text


def test_the_claim_fails_when_our_mean_is_outside_the_peers_interval(tmp_path):
    root = tmp_path / 'evidence-td3'
    for s in range(5):
        _fake_run(root, 'td3', s, [100, 400 + s])
        _fake_run(root, 'sb3_td3', s, [100, 1000 + 20 * s])
    report.main([str(root), '--docs', str(tmp_path / 'docs')])
    assert '| no:' in (tmp_path / 'docs' / 'results' / 'tables.md').read_text()
