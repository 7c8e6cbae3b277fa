"""A run continues under the other trainer (issue 48 item 2): an in-process `train` run under
`bringup --resume` (with the run's own configuration, not the default one), a graph run under
`train --resume`; a refused resume leaves the run directory as it found it, and a checkpoint
of a format this code does not read is refused in one line."""
import csv
import os
import subprocess
import sys

import pytest
import torch

from dexr_ros.records.checkpoints import CheckpointError, load_checkpoint

SMALL = ['--hidden', '8', '8', '--intrinsic-hidden', '8', '8', '--batch-size', '32',
         '--start-steps', '100', '--eval-every', '150', '--eval-episodes', '1',
         '--log-every', '50', '--threads', '1', '--precision', 'fp32']


def last_row(path):
    with open(path, newline='') as f:
        return list(csv.DictReader(f))[-1]


def bringup(*argv):
    return subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--no-progress', *argv],
                          capture_output=True, text=True, timeout=300)


def train(*argv):
    from dexr_ros.train import main
    return main([*argv, '--no-progress'])


@pytest.mark.ros
@pytest.mark.slow
def test_a_train_run_continues_under_bringup_resume(tmp_path, ros_domain_id):
    run = tmp_path / 'run'
    assert train('--task', 'Hopper', '--steps', '300', *SMALL, '--out', str(run)) == 0
    proc = bringup('--resume', str(run), '--steps', '500')
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    ckpt = load_checkpoint(run / 'checkpoint.pt')
    # Its own configuration (Hopper, (8, 8)), its 300 steps and 200 updates went on: 200 more
    # steps, one update each.
    assert ckpt['config']['task'] == 'Hopper' and ckpt['config']['agent']['td3']['hidden'] == [8, 8]
    assert ckpt['counters']['received'] == 500 and ckpt['learner']['updates'] == 400
    row = last_row(run / 'evaluations.csv')
    assert (int(row['env_steps']), int(row['updates'])) == (500, 400)
    assert 'size mismatch' not in proc.stderr


@pytest.mark.ros
@pytest.mark.slow
def test_a_graph_run_continues_under_train_resume(tmp_path, ros_domain_id):
    run = tmp_path / 'run'
    proc = bringup('--task', 'Hopper', '--steps', '300', *SMALL, '--out', str(run))
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    graph = load_checkpoint(run / 'checkpoint.pt')
    episodes = graph['counters']['episodes']
    assert graph['trainer'] == 'graph' and graph['run_id'] and graph['episodes'] == episodes
    assert train('--resume', str(run), '--steps', '500') == 0
    ckpt = load_checkpoint(run / 'checkpoint.pt')
    assert ckpt['trainer'] == 'in_process' and ckpt['counters']['received'] == 500
    assert ckpt['env_steps'] == 500 and ckpt['learner']['updates'] == 400
    assert ckpt['episodes'] > episodes                   # its episodes counted on
    row = last_row(run / 'evaluations.csv')
    assert (int(row['env_steps']), int(row['updates'])) == (500, 400)


def test_a_resume_of_another_shape_is_refused_before_anything_is_written(tmp_path):
    run = tmp_path / 'run'
    assert train('--task', 'Hopper', '--steps', '120', *SMALL, '--out', str(run)) == 0
    found = sorted(os.listdir(run))
    proc = bringup('--resume', str(run), '--hidden', '16', '16')
    assert proc.returncode != 0
    assert "agent.td3.hidden (8, 8)" in proc.stderr and len(proc.stderr.splitlines()) == 1
    assert sorted(os.listdir(run)) == found


def test_a_checkpoint_of_an_unknown_format_is_refused_in_one_line(tmp_path, capsys):
    run = tmp_path / 'run'
    assert train('--task', 'Hopper', '--steps', '120', *SMALL, '--out', str(run)) == 0
    ckpt = torch.load(run / 'checkpoint.pt', weights_only=True)
    torch.save({**ckpt, 'format': 99}, run / 'checkpoint.pt')
    with pytest.raises(CheckpointError, match='checkpoint format 99'):
        load_checkpoint(run / 'checkpoint.pt')
    capsys.readouterr()
    assert train('--resume', str(run)) == 2
    err = capsys.readouterr().err.strip()
    assert 'checkpoint format 99' in err and 'reads formats 1-3' in err
    assert len(err.splitlines()) == 1
    proc = bringup('--resume', str(run))
    assert proc.returncode != 0 and 'checkpoint format 99' in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


@pytest.mark.ros
@pytest.mark.slow
def test_a_resume_whose_learner_cannot_start_leaves_the_run_as_it_found_it(tmp_path,
                                                                          ros_domain_id):
    """The learner refuses an unreadable replay (one line, no respawn), and the bringup takes
    back what the start added (params/, logs/, keys/): a second try meets the same directory."""
    run = tmp_path / 'run'
    assert train('--task', 'Hopper', '--steps', '120', *SMALL, '--out', str(run)) == 0
    (run / 'replay.npz').write_bytes(b'not an npz')
    found = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    found_dirs = sorted(p.name for p in run.iterdir() if p.is_dir())
    proc = bringup('--resume', str(run))
    assert proc.returncode == 1
    assert 'replay.npz cannot be read back' in proc.stderr
    assert 'restart 1 of' not in proc.stderr                 # refused, not respawned
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == found
    assert sorted(p.name for p in run.iterdir() if p.is_dir()) == found_dirs


def test_the_resume_check_compares_the_networks_of_the_runs_algorithm(tmp_path):
    """An eipo graph run records its widths in td3.hidden too (the on-policy learner node's
    `hidden`): its resume compares eipo's widths only, and a TD3-family run its own."""
    from dexr_ros.core.config import RunConfig, replace, to_dict
    from dexr_ros.core.options import set_path
    from dexr_ros.supervisor.bringup import check_resumable
    eipo = set_path(set_path(replace(RunConfig(), task='Hopper'), 'agent.algorithm', 'eipo'),
                    'agent.eipo.hidden', (16, 16))
    recorded = set_path(eipo, 'agent.td3.hidden', (16, 16))
    torch.save({'format': 2, 'learner': {}, 'config': to_dict(recorded)},
               tmp_path / 'checkpoint.pt')
    check_resumable(tmp_path, eipo)                           # the same run: no refusal
    with pytest.raises(SystemExit, match=r'agent.eipo.hidden \(16, 16\)'):
        check_resumable(tmp_path, set_path(eipo, 'agent.eipo.hidden', (8, 8)))
    dexr = replace(RunConfig(), task='Hopper')
    torch.save({'format': 2, 'learner': {}, 'config': to_dict(dexr)}, tmp_path / 'checkpoint.pt')
    with pytest.raises(SystemExit, match=r'agent.td3.hidden \(256, 256\)'):
        check_resumable(tmp_path, set_path(dexr, 'agent.td3.hidden', (8, 8)))


def test_every_trainer_writes_the_one_schema_and_older_formats_read_as_it(tmp_path):
    """One schema (records/checkpoints.py): the shared fields in every checkpoint, a trainer's
    own fields only for it, and the per-trainer layouts of format 2 read as format 3 with the
    trainer they came from (told apart, then, by what they held)."""
    from dexr_ros.records.checkpoints import (COUNTERS, CHECKPOINT_FORMAT, checkpoint_state,
                                              upgraded_checkpoint)
    run = tmp_path / 'run'
    assert train('--task', 'Hopper', '--steps', '120', *SMALL, '--out', str(run)) == 0
    ckpt = load_checkpoint(run / 'checkpoint.pt')
    assert (ckpt['format'], ckpt['trainer']) == (CHECKPOINT_FORMAT, 'in_process')
    assert ckpt['counters']['received'] == ckpt['env_steps'] == 120
    assert ckpt['counters']['episodes'] == ckpt['episodes'] and 'resume' in ckpt
    shared = dict(config={}, learner={}, env_steps=3, episodes=1)
    with pytest.raises(ValueError, match=r"the eipo trainer writes no field\(s\) \['resume'\]"):
        checkpoint_state('eipo', **shared, resume={})
    with pytest.raises(ValueError, match='unknown trainer'):
        checkpoint_state('ray', **shared)
    with pytest.raises(ValueError, match=r"checkpoint counters without \['actor_ids'"):
        checkpoint_state('graph', **shared, counters={'received': 3})
    node_counters = {**dict.fromkeys(COUNTERS, 0), 'received': 7, 'episodes': 2,
                     'actor_ids': ['a'], 'actor_steps': [7]}
    old = {'in_process': {'env_steps': 5, 'episodes': 2, 'schedule': {}, 'precision': 'fp32'},
           'eipo': {'env_steps': 5, 'episodes': 2},
           'graph': {'env_steps': 7, 'run_id': 'r', 'counters': node_counters}}
    for trainer, fields in old.items():
        up = upgraded_checkpoint({'format': 2, 'learner': {}, 'config': {}, **fields})
        assert (up['format'], up['trainer']) == (3, trainer)
        assert set(up['counters']) == set(COUNTERS)
        assert (up['env_steps'], up['episodes']) == (up['counters']['received'],
                                                     up['counters']['episodes'])
    assert upgraded_checkpoint({'learner': {}, 'config': {}, **old['graph']})['counters'] \
        == node_counters                          # format 1: the node's own counters kept
    early = {k: v for k, v in node_counters.items() if k != 'episodes'}    # before episodes
    assert upgraded_checkpoint({'learner': {}, 'config': {}, 'counters': early})['episodes'] == 0
