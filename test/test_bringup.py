"""The bringup end to end in a subprocess: a short run trains, pushes weights and exits cleanly."""
import csv
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml
from dexr_msgs.msg import Action, LearnerStatus
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from dexr_ros.records.checkpoints import load_checkpoint

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def processes_mentioning(text):
    """Command lines of live processes that contain `text`, read from /proc (ps truncates
    its lines to $COLUMNS, which the test runner may set narrow)."""
    import os
    found = []
    for pid in filter(str.isdigit, os.listdir('/proc')):
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as f:
                cmd = f.read().replace(b'\0', b' ').decode(errors='replace')
            with open(f'/proc/{pid}/stat') as f:
                state = f.read().rsplit(')', 1)[1].split()[0]
        except OSError:
            continue
        if text in cmd and state != 'Z' and int(pid) != os.getpid():
            found.append(f'{pid} {cmd}')
    return found


LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def run_bringup(spin_until, config, out, *extra):
    """Run the bringup to its end while the test's executor spins; returns (code, output)."""
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(out), '--no-progress', *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        spin_until(lambda: proc.poll() is not None, 240.0, 'the bringup to finish')
        return proc.returncode, proc.stdout.read()
    finally:
        if proc.poll() is None:
            proc.kill()


def write_config(path, sim_extra=None):
    path.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'algorithm': 'dexr',
                                        'hidden': [16, 16], 'batch_size': 32, 'steps': 400,
                                        'start_steps': 100, 'eval_every': 200,
                                        'eval_episodes': 1, 'weights_every': 20,
                                        'log_every': 50, 'threads': 1}},
        'policy': {'ros__parameters': {'truncation_p': 0.05}},
        'sim': {'ros__parameters': {'horizon': 60, 'max_lag': 2, **(sim_extra or {})}}}))


def test_short_run_trains_pushes_weights_and_exits_clean(tmp_path, ros_context, executor,
                                                         spin_until):
    import rclpy
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    write_config(config)
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    versions, statuses = [], []
    probe.create_subscription(Action, '/action', lambda m: versions.append(m.policy_version),
                              100)
    probe.create_subscription(LearnerStatus, '/learner_status', statuses.append, LATCHED)
    code, output = run_bringup(spin_until, config, out)
    assert code == 0, output[-3000:]
    assert '[bringup] done' in output
    assert not processes_mentioning(str(out)), 'a node process outlived the bringup'

    assert statuses[-1].done and statuses[-1].trained_steps == 400
    assert statuses[-1].updates == 300                    # one update per step after warm-up
    assert statuses[-1].transitions_lost == 0             # the sim waited for the learner
    assert versions and versions == sorted(versions)      # the policy's version only rises
    assert versions[-1] >= 10                             # 300 updates / weights_every 20
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['env_steps'] == 400 and ckpt['learner']['updates'] == 300
    episodes = list(csv.DictReader(open(out / 'episodes.csv')))
    assert len(episodes) >= 5 and {'ext_steps', 'switched', 'return'} <= set(episodes[0])
    assert [int(r['env_steps']) for r in csv.DictReader(open(out / 'evaluations.csv'))] == \
        [200, 400]
    # Where the graph's data went (a maze: Figure 4a's coverage), as the runner keeps it.
    visits = np.load(out / 'visits.npz')
    assert visits['xy'].shape == (400, 2) and np.isfinite(visits['xy']).all()
    assert set(np.unique(visits['phase'])) <= {0, 1} and len(visits['phase']) == 400


def test_a_dying_child_is_named_and_the_rest_stopped(tmp_path, ros_domain_id):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    write_config(config, sim_extra={'horizon': -1})       # out of range: the sim refuses it
    # The timeout is the deadline: a bringup that waited on its other children would hang.
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                           '--out', str(out), '--no-progress'],
                          capture_output=True, text=True, timeout=180)
    assert proc.returncode == 1
    assert 'sim exited with code 2' in proc.stderr and 'horizon' in proc.stderr
    assert not processes_mentioning(str(out))


def test_two_actor_pairs_feed_one_learner(tmp_path, ros_context, executor, spin_until):
    import rclpy
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    write_config(config)
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    statuses, actions = [], {0: 0, 1: 0}
    probe.create_subscription(LearnerStatus, '/learner_status', statuses.append, LATCHED)
    for i in (0, 1):   # each pair talks in its own namespace
        probe.create_subscription(Action, f'/actor_{i}/action',
                                  lambda m, i=i: actions.__setitem__(i, actions[i] + 1), 100)
    code, output = run_bringup(spin_until, config, out, '--actors', '2')
    assert code == 0, output[-3000:]
    last = statuses[-1]
    assert last.done and last.trained_steps == 400 and last.updates == 300
    assert sorted(last.actor_ids) == [0, 1]
    # Both pairs' steps reached one learner: every step is trained on or counted as lost (a
    # sim may step before the learner has subscribed).
    assert sum(last.actor_processed_steps) == 400 + last.transitions_lost
    assert last.transitions_lost <= 2 * 3                # at most max_lag + 1 per actor
    assert min(last.actor_processed_steps) > 50         # both pairs did real work
    assert min(actions.values()) > 0                     # each in its own namespace
    assert not processes_mentioning(str(out))


def test_a_gymnasium_env_trains_through_the_graph(tmp_path, ros_domain_id):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    write_config(config, sim_extra={'horizon': 0})        # 0: the env's own 200 steps
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                           '--out', str(out), '--no-progress', '--task', 'gym:Pendulum-v1'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['env_steps'] == 400 and ckpt['learner']['updates'] == 300
    episodes = list(csv.DictReader(open(out / 'episodes.csv')))
    assert [int(r['length']) for r in episodes] == [200, 200]
    assert not processes_mentioning(str(out))


def test_a_user_task_decays_p_toward_one_over_its_own_time_limit():
    from dexr_ros.supervisor.bringup import build_parser, resolve_params

    def policy_params(task):
        params, _, _ = resolve_params(build_parser().parse_args(['--task', task]))
        return params['policy']
    # A.1: p decays toward 1/H; Pendulum's TimeLimit is 200 steps, Hopper keeps A.5's 0.001
    assert policy_params('gym:Pendulum-v1')['truncation_p_final'] == pytest.approx(1 / 200)
    assert policy_params('Hopper')['truncation_p_final'] == pytest.approx(0.001)
    # an unknown task is refused before any node starts, in one line naming it (as train does)
    with pytest.raises(SystemExit, match="task 'gym:NoSuchEnv-v0'"):
        policy_params('gym:NoSuchEnv-v0')


def test_the_progress_rate_follows_the_last_seconds_of_updates():
    from dexr_ros.supervisor.watch import WindowRate
    rate = WindowRate(window=10.0)
    assert rate.add(0.0, 0) == 0.0
    assert rate.add(5.0, 20) == pytest.approx(4.0)      # before the learner's first log window
    for t in range(6, 31):
        got = rate.add(float(t), 20 + 4 * (t - 5) if t <= 20 else 80 + 40 * (t - 20))
    assert got == pytest.approx(40.0, rel=0.15)           # the last 10 s, not the whole run


def test_the_progress_rate_starts_over_when_a_restarted_learner_counts_from_its_checkpoint():
    from dexr_ros.supervisor.watch import WindowRate
    rate = WindowRate(window=10.0)
    rate.add(0.0, 0)
    rate.add(5.0, 500)
    assert rate.add(6.0, 300) == 0.0                      # restarted: no negative rate
    assert rate.add(8.0, 320) == pytest.approx(10.0)


def test_the_respawn_limit_restarts_a_dying_node_that_many_times_then_gives_up(tmp_path,
                                                                             capsys):
    """--respawn N: a node that keeps dying is started N more times (the learner and the
    policy with resume:=true), then the bringup gives up on it and says so; a node that
    refused its parameters (code 2) is not restarted at all."""
    import os
    import types
    from dexr_ros.supervisor.children import Child
    from dexr_ros.supervisor.watch import supervise
    monitor = types.SimpleNamespace(take_pending=lambda: None, status=None, restarts=0,
                                    episodes=0, last_eval=None)
    stop = {'signal': None}
    dies = [sys.executable, '-c', 'import sys; sys.exit(5)']      # a crash
    learner = Child('learner', list(dies), tmp_path / 'learner.log', dict(os.environ))
    reason, dead = supervise([learner], monitor, 100, False, stop, respawn=2)
    assert (reason, dead) == ('died', learner)
    assert learner.restarts == 2 and monitor.restarts == 2
    assert learner.cmd[-2:] == ['-p', 'resume:=true']        # from its checkpoint
    err = capsys.readouterr().err
    assert 'restart 1 of 2' in err and 'restart 2 of 2' in err and 'restart 3' not in err
    assert '[bringup] restart 2' in learner.tail()
    learner.wait(5)
    # Refused parameters (2) and a full disk (3): the same start would fail the same way.
    for code in (2, 3):
        refuses = Child('sim', [sys.executable, '-c', f'import sys; sys.exit({code})'],
                        tmp_path / f'sim{code}.log', dict(os.environ))
        reason, dead = supervise([refuses], monitor, 100, False, stop, respawn=3)
        assert (reason, dead, refuses.restarts) == ('died', refuses, 0)
        refuses.wait(5)


def test_a_train_runs_config_yaml_starts_a_graph_run_with_the_same_settings(tmp_path,
                                                                            ros_domain_id):
    """One configuration behind both commands: the bringup takes the RunConfig a train run
    recorded, and its learner node records the same RunConfig (issue 40)."""
    from dexr_ros.train import main as train_main
    first, second = tmp_path / 'inproc', tmp_path / 'graph'
    assert train_main(['--task', 'PointMaze-MediumUMaze', '--steps', '300', '--start-steps',
                       '100', '--eval-every', '150', '--eval-episodes', '1', '--hidden', '8',
                       '8', '--intrinsic-hidden', '8', '8', '--batch-size', '32', '--lr',
                       '0.001', '--int-reward-scale', '0.5', '--intrinsic-target', 'delta',
                       '--truncation-p', '0.2', '--threads', '1', '--precision', 'fp32',
                       '--seed', '4', '--no-progress', '--out', str(first)]) == 0
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--config',
                           str(first / 'config.yaml'), '--out', str(second), '--no-progress'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    recorded = [yaml.safe_load((d / 'config.yaml').read_text()) for d in (first, second)]
    keys = set(recorded[0]) - {'population', 'device'}
    assert {k: recorded[1][k] for k in keys} == {k: recorded[0][k] for k in keys}
    assert recorded[1]['agent']['int_reward_scale'] == 0.5
    assert recorded[1]['truncation']['truncation_p'] == 0.2
    ckpt = load_checkpoint(second / 'checkpoint.pt')
    assert ckpt['env_steps'] == 300


def test_links_with_carrier_reads_sysfs(tmp_path):
    from dexr_ros.supervisor.network import links_with_carrier
    for name, carrier in (('lo', '1'), ('eth0', '1'), ('veth1', '0'), ('wlan0', None)):
        (tmp_path / name).mkdir()
        if carrier is not None:              # (an interface set down has no readable carrier)
            (tmp_path / name / 'carrier').write_text(carrier + '\n')
    assert links_with_carrier(tmp_path) == {'eth0'}
    assert links_with_carrier(tmp_path / 'absent') == set()
    # What a restart waits for: the run's links that are there and do not carry (one that is
    # gone for good holds nothing).
    from dexr_ros.supervisor.network import links_down
    assert links_down({'eth0', 'veth1', 'wlan0', 'gone0'}, tmp_path) == {'veth1', 'wlan0'}


def test_a_restart_waits_until_the_runs_links_carry_again(tmp_path, capsys, monkeypatch):
    """A node that died while a link of the run is down is started again only once the link
    carries (supervisor/network.py: started before, it would never use that link)."""
    import os
    import types
    from dexr_ros.supervisor import watch
    from dexr_ros.supervisor.children import Child
    carrying = {'polls': 0}

    def links():                     # eth0 down for the first 5 polls, then back
        carrying['polls'] += 1
        return {'eth0'} if carrying['polls'] > 5 else set()
    monkeypatch.setattr(watch, 'links_down', lambda wanted: wanted - links())
    monkeypatch.setattr(watch, 'POLL_SECONDS', 0.01)
    monitor = types.SimpleNamespace(take_pending=lambda: None, status=None, restarts=0,
                                    episodes=0, last_eval=None)
    learner = Child('learner', [sys.executable, '-c', 'import sys; sys.exit(5)'],
                    tmp_path / 'learner.log', dict(os.environ))
    reason, dead = watch.supervise([learner], monitor, 100, False, {'signal': None},
                                   respawn=1, links=frozenset({'eth0'}))
    assert (reason, dead, learner.restarts) == ('died', learner, 1)
    assert carrying['polls'] == 6            # held through every poll while eth0 was down
    err = capsys.readouterr().err
    assert err.count('its restart waits for eth0 to carry again') == 1, err
    assert 'restart 1 of 1' in err
    learner.wait(5)
