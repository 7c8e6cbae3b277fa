"""The experiments tool: a tiny grid runs in worker processes, resumes, and draws every figure."""
import json
import os

import pytest
import yaml

from dexr_ros.reporting import figures
from dexr_ros.reporting.runs import load_runs
from dexr_ros.grids import cells
from dexr_ros.grids import grid as experiments

pytestmark = pytest.mark.slow

TINY = {
    'seeds': [0],
    'budget': {'PointMaze': 300, 'locomotion': 300},
    'start_steps': 100, 'eval_every': 150, 'eval_episodes': 1, 'hidden': [8, 8],
    'population': 3,
    'cells': [
        {'tasks': ['PointMaze-MediumUMaze'], 'algorithms': ['td3', 'dexr', 'exp', 'derl'],
         'intrinsic': ['disagreement'], 'beta': [1, 100]},
        {'tasks': ['Hopper'], 'algorithms': ['td3', 'exp'], 'beta': [1]},
        {'tasks': ['Hopper'], 'algorithms': ['dexr'], 'beta': [1],
         'truncation': [[0.01, 0.001, 200], [0.1, 0.01, 100]]},
    ],
}


def test_grid_expansion_counts_td3_once_and_names_variants():
    specs = experiments.expand_grid(TINY)
    variants = sorted((s.task, s.variant) for s in specs)
    assert len(specs) == 7 + 2 + 2
    assert variants.count(('PointMaze-MediumUMaze', 'td3')) == 1
    assert ('Hopper', 'dexr-disagreement-b1-p0.1-f0.01-d100') in variants
    with pytest.raises(ValueError, match='unknown keys'):
        experiments.expand_grid({'cells': [{'tasks': ['Hopper'], 'betas': [1]}]})
    # EIPO under the official code's stage switch is a variant of its own.
    [official] = experiments.expand_grid({'seeds': [0], 'cells': [
        {'tasks': ['Hopper'], 'algorithms': ['eipo'], 'eipo_switch': ['normalised']}]})
    assert official.variant == 'eipo-disagreement-b1-normalised-switch'
    assert experiments.run_config(official).agent.eipo.switch_rule == 'normalised'
    # The per-episode decay factor of old grid files is not a number of steps: refused.
    with pytest.raises(ValueError, match=r'decay_steps \(whole env steps\)'):
        experiments.expand_grid({'cells': [{'tasks': ['Hopper'], 'algorithms': ['dexr'],
                                            'truncation': [[0.01, 0.001, 0.999]]}]})


def test_a_precision_list_trains_fp32_and_bf16_side_by_side(tmp_path, capfd):
    grid = {'seeds': [0, 1], 'budget': {'locomotion': 200}, 'start_steps': 100,
            'eval_every': 200, 'eval_episodes': 1, 'hidden': [8, 8], 'population': 4,
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3'],
                       'precision': ['fp32', 'bf16']}]}
    specs = experiments.expand_grid(grid)
    assert sorted(s.variant for s in specs) == ['td3', 'td3', 'td3-bf16', 'td3-bf16']
    jobs = experiments.pack_jobs(specs, 4)       # one precision per population job
    assert sorted(sorted(s.precision for s in job) for job in jobs) == [
        ['bf16', 'bf16'], ['fp32', 'fp32']]
    plain = {**grid, 'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3']}]}
    assert {s.precision for s in experiments.expand_grid({**plain, 'precision': 'bf16'})} \
        == {'bf16'}                               # the grid's own precision is the default
    with pytest.raises(ValueError, match="unknown precision 'fp16'"):
        experiments.expand_grid({**plain, 'precision': 'fp16'})
    with pytest.raises(ValueError, match='eipo trains in fp32 only'):
        experiments.expand_grid({'cells': [{'tasks': ['Hopper'], 'algorithms': ['eipo'],
                                            'precision': ['bf16']}]})
    path = tmp_path / 'grid.yaml'
    path.write_text(yaml.safe_dump(grid))
    assert experiments.main(['run', str(path), '--out', str(tmp_path / 'runs'),
                             '--workers', '1', '--no-figures']) == 0
    runs = load_runs(tmp_path / 'runs')
    assert sorted((r.precision, r.label) for r in runs) == [
        ('bf16', 'td3 bf16'), ('bf16', 'td3 bf16'), ('fp32', 'td3'), ('fp32', 'td3')]
    bf16_cfg = yaml.safe_load((tmp_path / 'runs' / 'Hopper' / 'td3-bf16' / 's0' /
                               'config.yaml').read_text())
    assert bf16_cfg['precision'] == 'bf16' and bf16_cfg['population'] == 2
    # Each job says how far it got at every evaluation (the grid's log of a long run).
    out = capfd.readouterr().out
    assert out.count('[experiments] Hopper td3 x2: step 200/200 (') == 2, out
    # and the grid, after each job, how many are done and what is left at this pace.
    assert '[experiments] 1 of 2 jobs done, ~0h' in out and '[experiments] 2 of 2 jobs done\n' \
        in out


def test_the_grids_pace_is_the_mean_job_time_over_the_jobs_left():
    from dexr_ros.grids.grid import grid_pace
    assert grid_pace(3, 12, 3 * 3600.0) == '3 of 12 jobs done, ~9h00m left at this pace'
    assert grid_pace(12, 12, 100.0) == '12 of 12 jobs done'


def test_runs_of_one_shape_pack_into_population_jobs():
    specs = experiments.expand_grid(TINY)
    jobs = experiments.pack_jobs(specs, 3)
    flat = [s for job in jobs for s in job]
    assert len(flat) == len(specs) and set(flat) == set(specs)       # every run, once
    assert max(len(job) for job in jobs) <= 3
    four = [cells.RunSpec('Hopper', 'exp', 'icm', 1.0, seed, 300) for seed in range(4)]
    assert [len(j) for j in experiments.pack_jobs(four, 3)] == [3, 1]     # capped at K
    for job in jobs:
        assert len({cells.shape_of(s) for s in job}) == 1         # one shape per job
    # dexr on PointMaze: beta 1 and 100 share a shape -> one job of two members.
    maze_dexr = [j for j in jobs if j[0].task == 'PointMaze-MediumUMaze'
                 and j[0].algorithm == 'dexr']
    assert [len(j) for j in maze_dexr] == [2]
    assert all(len(j) == 1 for j in experiments.pack_jobs(specs, 1))
    ros = cells.RunSpec('Hopper', 'dexr', 'disagreement', 1.0, 0, 300, via_ros=True)
    assert experiments.pack_jobs([ros, ros], 4) == [(ros,), (ros,)]
    with pytest.raises(ValueError, match='population must be >= 1'):
        experiments.pack_jobs(specs, 0)


def test_tiny_grid_runs_resumes_and_draws_every_figure(tmp_path, capsys):
    grid = tmp_path / 'tiny.yaml'
    grid.write_text(yaml.safe_dump(TINY))
    root = tmp_path / 'grid'
    root_, failures = experiments.run_grid(grid, root, workers=2)
    assert not failures
    specs = experiments.expand_grid(TINY)
    assert all(experiments.is_finished(s, root) for s in specs)

    # Interrupt: one run lost its summary (it was killed before the end) -> only it reruns.
    victim = specs[3].directory(root)
    (victim / 'summary.json').unlink()
    stamps = {s: (s.directory(root) / 'summary.json').stat().st_mtime_ns
              for s in specs if s != specs[3]}
    capsys.readouterr()
    experiments.run_grid(grid, root, workers=1)
    assert f'{len(specs) - 1} finished, 1 to run' in capsys.readouterr().out
    assert (victim / 'summary.json').is_file()
    assert all((s.directory(root) / 'summary.json').stat().st_mtime_ns == t
               for s, t in stamps.items())
    assert json.loads((victim / 'summary.json').read_text())['variant'] == specs[3].variant
    # Which CPU it ran on, for the results page (another CPU model diverges bitwise).
    from dexr_ros.records.host import cpu_description
    assert json.loads((victim / 'summary.json').read_text())['cpu'] == cpu_description()

    paths = figures.make_all(root, tmp_path / 'figs')
    names = sorted(p.name for p in paths)
    for expected in ('learning_curves_beta1.png', 'learning_curves_beta100.png',
                     'visitation_PointMaze-MediumUMaze.png', 'rollouts_PointMaze-MediumUMaze.png',
                     'q_bellman_Hopper.png', 'q_bellman_PointMaze-MediumUMaze.png',
                     'truncation_Hopper.png', 'beta_sensitivity.png', 'final_scores.md',
                     'coverage.md'):
        assert expected in names
    for p in paths:
        assert p.stat().st_size > 1000 or p.suffix == '.md', p
    table = (tmp_path / 'figs' / 'final_scores.md').read_text()
    assert 'dexr (disagreement), beta 100' in table and '| Hopper | td3 |' in table


def test_an_interrupted_population_job_resumes_from_its_checkpoint(tmp_path, capfd):
    from dexr_ros.records.checkpoints import load_checkpoint
    from dexr_ros.runners.train import PopulationTrainer
    grid = {'seeds': [0, 1], 'budget': {'locomotion': 300}, 'start_steps': 100,
            'eval_every': 150, 'eval_episodes': 1, 'hidden': [8, 8], 'population': 2,
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3']}]}
    path, root = tmp_path / 'g.yaml', tmp_path / 'grid'
    path.write_text(yaml.safe_dump(grid))
    specs = experiments.expand_grid(grid)
    outs = [s.directory(root) for s in specs]
    cut = PopulationTrainer([experiments.run_config(s) for s in specs], outs, progress=False)
    assert cut.train(stop_after=150) is None              # killed after its checkpoint at 150
    capfd.readouterr()
    _, failures = experiments.run_grid(path, root, workers=1)
    assert not failures
    assert 'resuming 2 run(s) of Hopper td3 from step 150' in capfd.readouterr().out
    for out in outs:
        ckpt = load_checkpoint(out / 'checkpoint.pt')
        assert ckpt['env_steps'] == 300 and ckpt['learner']['updates'] == 200
        assert json.loads((out / 'summary.json').read_text())['resumed_at_step'] == 150
        assert [r.split(',')[0] for r in (out / 'evaluations.csv').read_text().split()[1:]] \
            == ['150', '300']


def test_ctrl_c_stops_the_grid_keeps_checkpoints_and_the_same_command_resumes(tmp_path):
    """SIGINT to the grid's process group (a terminal's Ctrl-C): the running job checkpoints,
    queued jobs never start, exit 130; running the same command again finishes the grid."""
    import os
    import signal
    import subprocess
    import sys
    import time
    grid = {'seeds': [0], 'budget': {'locomotion': 4000}, 'start_steps': 100,
            'eval_every': 0, 'eval_episodes': 0, 'hidden': [8, 8],
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp']}]}
    path, root = tmp_path / 'g.yaml', tmp_path / 'grid'
    path.write_text(yaml.safe_dump(grid))
    cmd = [sys.executable, '-m', 'dexr_ros.experiments', 'run', str(path), '--out', str(root),
           '--workers', '1', '--no-figures']
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    while not list(root.rglob('train.csv')) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert list(root.rglob('train.csv')), 'the first job never started'
    os.killpg(proc.pid, signal.SIGINT)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, out[-2000:]
    assert 'interrupted' in out and 'Traceback' not in out
    started = [p.parent for p in root.rglob('config.yaml')]
    assert len(started) == 1                      # the queued job was dropped, not started
    assert (started[0] / 'checkpoint.pt').is_file()
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert 'resuming 1 run(s)' in done.stdout
    assert len(list(root.rglob('summary.json'))) == 2


def test_extend_from_continues_finished_runs_to_a_larger_budget(tmp_path, capfd):
    """A maze (constant p) continues from the shorter grid's runs and equals a run given the
    larger budget from the start; Hopper (A.5's decay is set by the budget) starts over."""
    # Hopper's p decays over budget / 1000 episodes: 1 episode at 1050 steps, 2 at 2100.
    small = {'seeds': [0, 1], 'budget': {'PointMaze': 150, 'locomotion': 1050},
             'start_steps': 100, 'eval_every': 75, 'eval_episodes': 1, 'hidden': [8, 8],
             'population': 2, 'cells': [{'tasks': ['PointMaze-MediumUMaze', 'Hopper'],
                                         'algorithms': ['td3']}]}
    large = {**small, 'budget': {'PointMaze': 300, 'locomotion': 2100}}
    maze_only = {**large, 'cells': [{'tasks': ['PointMaze-MediumUMaze'], 'algorithms': ['td3']}]}
    paths = {}
    for name, grid in (('small', small), ('large', large), ('maze', maze_only)):
        paths[name] = tmp_path / f'{name}.yaml'
        paths[name].write_text(yaml.safe_dump(grid))
    assert experiments.main(['run', str(paths['small']), '--out', str(tmp_path / 'small'),
                             '--workers', '1', '--no-figures']) == 0
    capfd.readouterr()
    assert experiments.main(['run', str(paths['large']), '--out', str(tmp_path / 'long'),
                             '--workers', '1', '--no-figures',
                             '--extend-from', str(tmp_path / 'none'),
                             '--extend-from', str(tmp_path / 'small')]) == 0
    out = capfd.readouterr().out
    assert 'continuing 2 run(s) of PointMaze-MediumUMaze td3 from' in out
    assert 'at step 150 to 300' in out
    assert "Hopper td3: not continued from" in out and 'decay is chosen for the budget' in out
    assert experiments.main(['run', str(paths['maze']), '--out', str(tmp_path / 'fresh'),
                             '--workers', '1', '--no-figures']) == 0
    for seed in (0, 1):
        maze = tmp_path / 'long' / 'PointMaze-MediumUMaze' / 'td3' / f's{seed}'
        fresh = tmp_path / 'fresh' / 'PointMaze-MediumUMaze' / 'td3' / f's{seed}'
        summary = json.loads((maze / 'summary.json').read_text())
        assert summary['continued_from'] == str(tmp_path / 'small')
        assert summary['continued_at_step'] == 150
        assert (maze / 'evaluations.csv').read_text().split()[0] == \
            (fresh / 'evaluations.csv').read_text().split()[0]
        rows = [r.split(',') for r in (maze / 'evaluations.csv').read_text().split()[1:]]
        fresh_rows = [r.split(',') for r in (fresh / 'evaluations.csv').read_text().split()[1:]]
        assert [r[0] for r in rows] == ['75', '150', '225', '300']
        assert rows == fresh_rows
        hopper = tmp_path / 'long' / 'Hopper' / 'td3' / f's{seed}'
        assert 'continued_from' not in json.loads((hopper / 'summary.json').read_text())
    # The shorter grid's runs are left as they were.
    assert json.loads((tmp_path / 'small' / 'PointMaze-MediumUMaze' / 'td3' / 's0' /
                       'summary.json').read_text())['env_steps'] == 150


def test_only_runs_the_part_of_a_grid_it_names_and_the_rest_runs_later(tmp_path, capfd):
    grid = {'seeds': [0, 1], 'budget': {'locomotion': 200}, 'start_steps': 100,
            'eval_every': 100, 'eval_episodes': 1, 'hidden': [8, 8],
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp'], 'beta': [1]}]}
    path, root = tmp_path / 'grid.yaml', tmp_path / 'runs'
    path.write_text(yaml.safe_dump(grid))
    specs = experiments.expand_grid(grid)
    assert [s.variant for s in experiments.selected(specs, ['*/td3*', 'Hopper/exp*/s1'])] \
        == ['td3', 'td3', 'exp-disagreement-b1']
    with pytest.raises(ValueError, match=r"--only \*/dexr\* matches none of the grid's runs "
                                         r"\(named <task>/<variant>/s<seed>, e.g. Hopper/td3/s0\)"):
        experiments.selected(specs, ['*/td3*', '*/dexr*'])      # one dead pattern of two
    assert experiments.main(['run', str(path), '--out', str(root), '--workers', '1',
                             '--no-figures', '--only', 'Hopper/td3/*']) == 0
    done = sorted(s.variant for s in specs if (s.directory(root) / 'summary.json').is_file())
    assert done == ['td3', 'td3']
    assert '[experiments] 2 runs in ' in capfd.readouterr().out
    assert experiments.main(['run', str(path), '--out', str(root), '--workers', '1',
                             '--no-figures']) == 0
    assert f'4 runs in {root}: 2 finished, 2 to run' in capfd.readouterr().out
    assert all((s.directory(root) / 'summary.json').is_file() for s in specs)
    assert experiments.main(['run', str(path), '--out', str(root), '--only', 'x/*']) == 2


def test_only_runs_a_chosen_runs_whole_population(tmp_path, capfd):
    """Packed before the choice: seed 0 alone brings its population (seeds 0 and 1) with it,
    so an interrupted part resumes under any later selection."""
    grid = {'seeds': [0, 1], 'budget': {'locomotion': 200}, 'start_steps': 100,
            'eval_every': 100, 'eval_episodes': 1, 'hidden': [8, 8], 'population': 2,
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp'], 'beta': [1]}]}
    path, root = tmp_path / 'grid.yaml', tmp_path / 'runs'
    path.write_text(yaml.safe_dump(grid))
    assert experiments.main(['run', str(path), '--out', str(root), '--workers', '1',
                             '--no-figures', '--only', 'Hopper/td3/s0']) == 0
    assert '2 runs in ' in capfd.readouterr().out
    done = [(s.variant, s.seed) for s in experiments.expand_grid(grid)
            if (s.directory(root) / 'summary.json').is_file()]
    assert done == [('td3', 0), ('td3', 1)]


def test_status_says_where_each_job_stands_without_touching_the_runs(tmp_path):
    grid = {'seeds': [0, 1], 'budget': {'locomotion': 10000}, 'population': 2,
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp', 'dexr'],
                       'beta': [1]}]}
    path, root = tmp_path / 'grid.yaml', tmp_path / 'runs'
    path.write_text(yaml.safe_dump(grid))
    td3, exp, _ = experiments.pack_jobs(experiments.expand_grid(grid), 2)
    for spec in td3:                                   # both members finished
        spec.directory(root).mkdir(parents=True)
        (spec.directory(root) / 'summary.json').write_text('{}')
    for spec, step in zip(exp, (4000, 3000)):          # in lockstep: the slower one counts
        spec.directory(root).mkdir(parents=True)
        (spec.directory(root) / 'train.csv').write_text(
            f'env_steps,updates,steps_per_second\n1000,0,50.0\n{step},{step - 1000},2.0\n')
    lines = experiments.grid_status(path, root)
    assert lines[0] == f'{root}: 6 runs in 3 job(s), 2 finished'
    assert lines[1] == '  Hopper td3 x2: finished'
    # 7000 steps left at 2 steps/s: 3500 s.
    assert lines[2] == ('  Hopper exp (disagreement) x2: step 3000 of 10000 (30%), 2.0 steps/s '
                        'in its last window, ~0h58m left at that rate')
    assert lines[3] == '  Hopper dexr (disagreement) x2: not started'
    assert experiments.main(['status', str(path), '--out', str(root)]) == 0
    assert sorted(p.name for p in exp[0].directory(root).iterdir()) == ['train.csv']
    # A job whose log has not grown for three windows (here 1000 steps at 2 steps/s: 25 min)
    # is said to be stopped: status cannot see the grid's process.
    csv_path = exp[0].directory(root) / 'train.csv'
    mtime = csv_path.stat().st_mtime
    os.utime(csv_path, (mtime - 1400, mtime - 1400))
    assert experiments.grid_status(path, root)[2] == lines[2]
    os.utime(csv_path, (mtime - 7500, mtime - 7500))
    assert experiments.grid_status(path, root)[2] == lines[2] + (
        '; nothing logged for 2h05m: not running?')


def test_a_missing_or_malformed_grid_is_refused_in_one_line(tmp_path, capsys):
    bad = tmp_path / 'bad.yaml'
    for text, reason in (('cells: 3', 'is a mapping whose `cells` is a list of mappings'),
                         ('cells: [{tasks: [Hopper], algorithms: [ppo]}]',
                          "unknown algorithm 'ppo'"),
                         ('cells: [', 'is not YAML')):
        bad.write_text(text)
        for cmd in ('status', 'run'):
            assert experiments.main([cmd, str(bad), '--out', str(tmp_path / 'r')]) == 2
            err = capsys.readouterr().err
            assert err.startswith('error: ') and reason in err and 'Traceback' not in err
    assert experiments.main(['status', str(tmp_path / 'none.yaml')]) == 2
    assert 'cannot read the grid file' in capsys.readouterr().err
    assert not (tmp_path / 'r').exists()                  # nothing written for a bad grid


@pytest.mark.ros
@pytest.mark.slow
def test_a_via_ros_cell_trains_through_the_graph(tmp_path, ros_domain_id):
    """A grid cell with via_ros: the bringup's three node processes train it (the
    evidence-ros comparison's path); its run directory has the learner's record, and the
    report reads it as a graph run."""
    from dexr_ros.records.runio import load_arrays
    grid = {'seeds': [0], 'budget': {'PointMaze': 300}, 'start_steps': 100, 'eval_every': 150,
            'eval_episodes': 1, 'hidden': [8, 8], 'intrinsic_hidden': [8, 8],
            'cells': [{'tasks': ['PointMaze-MediumUMaze'], 'algorithms': ['dexr'],
                       'beta': [1], 'via_ros': True}]}
    path, root = tmp_path / 'g.yaml', tmp_path / 'grid'
    path.write_text(yaml.safe_dump(grid))
    _, failures = experiments.run_grid(path, root, workers=1)
    assert not failures
    (spec,) = experiments.expand_grid(grid)
    out = spec.directory(root)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['via_ros'] is True and summary['env_steps'] == 300
    assert (out / 'logs' / 'learner.log').is_file()          # the graph's, not in-process
    evals = [int(r.split(',')[0]) for r in (out / 'evaluations.csv').read_text().split()[1:]]
    assert evals == [150, 300]
    assert len(load_arrays(out / 'replay.npz')['reward']) == 300
    assert [r.via_ros for r in load_runs(root)] == [True]


def test_a_grid_keeps_its_finished_runs_and_resumes_from_the_kept_files_alone(tmp_path, capsys,
                                                                              monkeypatch):
    """A `kept:` folder (what git holds of a campaign): each finished job's small files go
    there, and on a machine that lost the run directories the same command reruns nothing.
    A remedy cell (issue 46) trains with its actor update and is named by it."""
    monkeypatch.chdir(tmp_path)
    grid = {**TINY, 'population': 2, 'kept': 'kept/remedy', 'cells': [
        {'tasks': ['PointMaze-MediumUMaze'], 'algorithms': ['dexr'], 'beta': [100],
         'actor': [{}, {'q_term': 'normalised', 'preact_penalty': 0.01}]}]}
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(grid))
    _, failures = experiments.run_grid(path, tmp_path / 'runs', workers=1)
    assert not failures
    specs = experiments.expand_grid(grid)
    assert sorted(s.variant for s in specs) == ['dexr-disagreement-b100',
                                                'dexr-disagreement-b100-qnorm-pen0.01']
    for s in specs:
        kept = s.directory(tmp_path / 'kept' / 'remedy')
        assert {'summary.json', 'config.yaml', 'evaluations.csv'} <= {p.name for p in
                                                                     kept.iterdir()}
        assert not (kept / 'checkpoint.pt').exists()
    remedied = yaml.safe_load((specs[1].directory(tmp_path / 'runs') / 'config.yaml')
                              .read_text())['agent']['actor']
    assert remedied['q_term'] == 'normalised' and remedied['preact_penalty'] == 0.01
    runs = load_runs(tmp_path / 'kept' / 'remedy')
    assert sorted(r.label for r in runs) == ['dexr (disagreement)',
                                             'dexr (disagreement) [qnorm-pen0.01]']
    import shutil
    shutil.rmtree(tmp_path / 'runs')          # the machine went away; git kept the rest
    capsys.readouterr()
    experiments.run_grid(path, tmp_path / 'runs', workers=1)
    assert '2 finished, 0 to run' in capsys.readouterr().out
