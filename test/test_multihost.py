"""Learner on one host, actors on another: two network namespaces joined by a veth pair, made
by the test, the nodes talking only over the veth addresses (UDP; no shared memory)."""
import os
import shutil
import subprocess
import sys
import time

import pytest
import yaml

from dexr_ros.records.checkpoints import load_checkpoint
from test_faults import pid_of

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _ip(*args, ns=None, check=True):
    cmd = (['ip', 'netns', 'exec', ns] if ns else []) + ['ip', *args]
    return subprocess.run(cmd, capture_output=True, text=True, check=check)


def _netns_unavailable():
    if shutil.which('ip') is None:
        return 'iproute2 (ip) is not installed'
    probe = f'dexr_probe_{os.getpid()}'
    out = subprocess.run(['ip', 'netns', 'add', probe], capture_output=True, text=True)
    if out.returncode != 0:
        return f'ip netns add is not permitted here: {out.stderr.strip()}'
    subprocess.run(['ip', 'netns', 'del', probe], capture_output=True)
    return None


@pytest.fixture
def two_hosts():
    reason = _netns_unavailable()
    if reason:
        pytest.skip(reason)       # said, never silent: the reason shows in the summary (-ra)
    tag = os.getpid() % 100000
    hosts = [(f'dexr_a{tag}', f'dxa{tag}', '10.231.0.1'), (f'dexr_b{tag}', f'dxb{tag}',
                                                             '10.231.0.2')]
    try:
        for ns, _, _ in hosts:
            subprocess.run(['ip', 'netns', 'add', ns], check=True)
        _ip('link', 'add', hosts[0][1], 'type', 'veth', 'peer', 'name', hosts[1][1])
        for ns, dev, addr in hosts:
            _ip('link', 'set', dev, 'netns', ns)
            _ip('addr', 'add', f'{addr}/24', 'dev', dev, ns=ns)
            _ip('link', 'set', dev, 'multicast', 'on', 'up', ns=ns)
            _ip('link', 'set', 'lo', 'up', ns=ns)
            _ip('route', 'add', '224.0.0.0/4', 'dev', dev, ns=ns)   # DDS discovery multicast
        yield hosts
    finally:
        for ns, _, _ in hosts:
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)


def _bringup(ns, config, out, *args):
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS='UDPv4')   # no shared memory
    env.pop('ROS_STATIC_PEERS', None)
    return subprocess.Popen(['ip', 'netns', 'exec', ns, sys.executable, '-m',
                             'dexr_ros.bringup', '--config', str(config), '--out', str(out),
                             '--no-progress', '--discovery', 'subnet', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env)


def _split_run(two_hosts, tmp_path, steps, actors, checkpoint_every=0):
    """A run split over the two hosts: the learner on a, `actors` sim+policy pairs on b.
    Returns the two bringup processes and their run directories."""
    (ns_a, _, _), (ns_b, _, _) = two_hosts
    config = tmp_path / 'config.yaml'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [16, 16],
                                        'batch_size': 16, 'steps': steps, 'start_steps': 100,
                                        'eval_every': 0, 'weights_every': 20, 'log_every': 50,
                                        'threads': 1, 'checkpoint_every': checkpoint_every}},
        'sim': {'ros__parameters': {'horizon': 60}}}))
    out_a, out_b = tmp_path / 'learner_host', tmp_path / 'actor_host'
    learner = _bringup(ns_a, config, out_a, '--role', 'learner', '--actors', str(actors))
    deadline = time.monotonic() + 60
    while not (out_a / 'keys' / f'actor-{actors - 1}.key').is_file():
        assert learner.poll() is None and time.monotonic() < deadline, learner.stdout.read()
        time.sleep(0.2)
    # "Copy" to the other host what it needs, and only that: the learner's public key and its
    # actors' keys (here the same file system, the keys' mode 0600 kept).
    keys_b = tmp_path / 'actor_host_keys'
    keys_b.mkdir(mode=0o700)
    for name in ('learner.pub', *(f'actor-{i}.key' for i in range(actors))):
        shutil.copy2(out_a / 'keys' / name, keys_b / name)
    actor_host = _bringup(ns_b, config, out_b, '--role', 'actors', '--actors', str(actors),
                          '--key-dir', str(keys_b))
    return learner, actor_host, out_a, out_b


def test_actors_on_another_host_feed_the_learner_over_the_veth(two_hosts, tmp_path,
                                                               ros_domain_id):
    _, (ns_b, dev_b, _) = two_hosts
    learner, actors, out_a, out_b = _split_run(two_hosts, tmp_path, steps=300, actors=2)
    try:
        _finish(learner, actors)
    finally:
        _kill(learner, actors)
    ckpt = load_checkpoint(out_a / 'checkpoint.pt')
    assert ckpt['env_steps'] == 300 and ckpt['learner']['updates'] == 200
    assert not (out_a / 'logs' / 'sim.log').exists()          # no actor ran on host a
    assert not (out_b / 'logs' / 'learner.log').exists()      # no learner on host b
    # The data crossed the veth: host b sent far more than discovery chatter.
    sent = int(subprocess.run(['ip', 'netns', 'exec', ns_b, 'cat',
                               f'/sys/class/net/{dev_b}/statistics/tx_bytes'],
                              capture_output=True, text=True).stdout)
    assert sent > 300 * 100, sent


def _logged_steps(run_dir):
    path = run_dir / 'train.csv'
    if not path.is_file():
        return 0
    rows = path.read_text().splitlines()[1:]
    return int(float(rows[-1].split(',')[0])) if rows else 0


def _wait_for_steps(run_dir, steps, learner, actors):
    deadline = time.monotonic() + 180
    while _logged_steps(run_dir) < steps:
        assert learner.poll() is None and actors.poll() is None, learner.stdout.read()
        assert time.monotonic() < deadline, f'the run did not reach step {steps}'
        time.sleep(0.2)


def _heal(ns, dev):
    _ip('link', 'set', dev, 'up', ns=ns)
    _ip('route', 'add', '224.0.0.0/4', 'dev', dev, ns=ns, check=False)   # gone with the link


def _finish(learner, actors):
    """Both hosts' bringups to their end: their outputs, each having exited 0."""
    learner.wait(timeout=240)
    actors.wait(timeout=60)
    out_learner, out_actors = learner.stdout.read(), actors.stdout.read()
    assert learner.returncode == 0, out_learner[-3000:]
    assert actors.returncode == 0, out_actors[-3000:]
    return out_learner, out_actors


def _kill(*procs):
    for p in procs:
        if p.poll() is None:
            p.kill()


def test_a_partition_between_the_hosts_holds_the_actors_and_the_run_finishes_exactly(
        two_hosts, tmp_path, ros_domain_id):
    """Issue 42: the link between the hosts taken down for 30 s mid-run. The actors wait
    (lockstep: a sim steps only when the learner has acknowledged its last transition, and
    re-sends the last one meanwhile), so nothing is trained twice and at most the transitions in
    flight are lost, each counted; after the heal the run finishes its budget with exact counts
    and no node restarted."""
    _, (ns_b, dev_b, _) = two_hosts
    learner, actors, out_a, out_b = _split_run(two_hosts, tmp_path, steps=600, actors=1)
    try:
        _wait_for_steps(out_a, 200, learner, actors)      # mid-run: learning has started
        _ip('link', 'set', dev_b, 'down', ns=ns_b)
        cut_at = _logged_steps(out_a)
        time.sleep(30)                                    # the partition itself
        held = _logged_steps(out_a)
        _heal(ns_b, dev_b)
        out_learner, out_actors = _finish(learner, actors)
    finally:
        _kill(learner, actors)
    # No progress without the actors (at most the log rows already in flight), then all of it.
    assert held - cut_at <= 50, (cut_at, held)
    ckpt = load_checkpoint(out_a / 'checkpoint.pt')
    c = ckpt['counters']
    assert ckpt['env_steps'] == 600 and ckpt['learner']['updates'] == 500
    # Exact: every step the actor took was trained once or counted as lost. Lost: at most the
    # transitions in flight when the link went (the sim runs up to max_lag, 4, ahead and
    # re-sends only its last one).
    assert c['received'] == 600 and c['actor_steps'] == [c['received'] + c['lost']], c
    assert c['lost'] <= 4 and c['duplicates'] >= 0, c
    assert 'restart' not in out_learner.lower() and 'restart' not in out_actors.lower()
    # The learner said the actor went silent (after actor_silence_s, 10 s) and came back.
    log = (out_a / 'logs' / 'learner.log').read_text()
    assert 'no transition from actor 0 for' in log and 'actor 0 is back after' in log, log[-2000:]


def test_a_learner_killed_during_a_partition_is_respawned_and_the_actors_take_its_weights(
        two_hosts, tmp_path, ros_domain_id):
    """Issue 42: the link down, the learner killed (-9) while it is. The bringup holds its
    restart until the link carries again (a DDS participant started during the partition never
    used the link: without the hold the run hung for good), then starts it from its last
    checkpoint; the actors take its weights (versions past the old ones) and the run finishes."""
    import signal
    _, (ns_b, dev_b, _) = two_hosts
    learner, actors, out_a, out_b = _split_run(two_hosts, tmp_path, steps=600, actors=1,
                                               checkpoint_every=100)
    try:
        _wait_for_steps(out_a, 250, learner, actors)
        _ip('link', 'set', dev_b, 'down', ns=ns_b)
        before = load_checkpoint(out_a / 'checkpoint.pt')['counters']['version']
        pid = pid_of('dexr_ros.nodes.learner', out_a)
        assert pid
        os.kill(pid, signal.SIGKILL)
        deadline = time.monotonic() + 10          # held while the link is down
        while time.monotonic() < deadline:
            assert pid_of('dexr_ros.nodes.learner', out_a) in (None, pid), \
                'restarted during the partition'
            time.sleep(0.2)
        _heal(ns_b, dev_b)
        out_learner, _ = _finish(learner, actors)
    finally:
        _kill(learner, actors)
    assert 'its restart waits for' in out_learner and 'restart 1 of' in out_learner, \
        out_learner[-3000:]
    ckpt = load_checkpoint(out_a / 'checkpoint.pt')
    c = ckpt['counters']
    assert ckpt['env_steps'] == 600 and c['version'] > before, c
    # Every step trained once or counted lost (what the actor took while no learner heard).
    assert c['received'] == 600 and c['actor_steps'] == [c['received'] + c['lost']], c
