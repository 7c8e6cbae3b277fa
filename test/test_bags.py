"""A run recorded the ROS way (a rosbag2 bag, MCAP), read back by a second library, refused
row by row where it is bad, readable when cut short, and replayed into a replay buffer."""
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import yaml

from dexr_ros.records.bags import BagWriter, qos_profile, read_messages, transitions
from dexr_ros.records.checkpoints import load_checkpoint
from dexr_ros.records.runio import load_arrays

OBS, ACT = 4, 2


def transition_bytes(obs, action, reward=0.5, phase=0, n=0, signer=None):
    from rclpy.serialization import serialize_message
    from dexr_msgs.msg import Transition
    from dexr_ros.nodes.messages import to_f32
    msg = Transition(actor_id=0, episode=0, step=n, actor_steps=n + 1, reward=float(reward),
                     phase=phase)
    msg.observation, msg.next_observation = to_f32(obs), to_f32(np.asarray(obs) + 1)
    msg.action = to_f32(action)
    return serialize_message(signer.sign(msg) if signer is not None else msg)


def write_bag(path, rows, chunk_size=1 << 20):
    writer = BagWriter(path, {'/transition': ('dexr_msgs/msg/Transition', qos_profile())},
                       chunk_size=chunk_size)
    for i, data in enumerate(rows):
        writer.write('/transition', data, 1_000_000_000 + i)
    writer.close()
    return path


def test_bad_rows_are_refused_one_by_one_with_their_reasons(tmp_path):
    good = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i) for i in range(5)]
    bad = [transition_bytes(np.full(OBS, np.nan), np.zeros(ACT), n=10),      # NaN
           transition_bytes(np.zeros(OBS + 1), np.zeros(ACT), n=11),         # wrong size
           transition_bytes(np.zeros(OBS), np.zeros(ACT), phase=7, n=12),    # unknown phase
           good[1]]                                                          # re-sent
    bag = write_bag(tmp_path / 'bag', good[:2] + bad + good[2:])
    rows, refused = transitions(bag, OBS, ACT)
    assert len(rows) == 5 and [r[0][0] for r in rows] == [0, 1, 2, 3, 4]
    assert refused == {'NaN or inf': 1, 'wrong size': 1, 'unknown phase': 1, 'duplicate': 1}
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['storage_identifier'] == 'mcap' and meta['message_count'] == 9
    qos = meta['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles']
    assert qos[0]['reliability'] == 'reliable'


def test_a_bag_cut_short_reads_up_to_its_last_whole_chunk(tmp_path):
    rows = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i)
            for i in range(400)]
    bag = write_bag(tmp_path / 'bag', rows, chunk_size=4096)     # many small chunks
    cut = tmp_path / 'cut'
    shutil.copytree(bag, cut)
    mcap = next(cut.glob('*.mcap'))
    data = mcap.read_bytes()
    mcap.write_bytes(data[:len(data) // 2])           # the recorder died mid-run
    got = [m for _, _, m, _ in read_messages(cut)]
    assert 0 < len(got) < 400
    assert [int(m.observation[0]) for m in got] == list(range(len(got)))   # in order, whole


@pytest.mark.ros
@pytest.mark.slow
def test_a_recorded_run_reads_back_as_the_learner_counted_and_replays(tmp_path, ros_domain_id):
    import mcap.reader
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [8, 8],
                                        'batch_size': 16, 'steps': 300, 'start_steps': 50,
                                        'eval_every': 150, 'eval_episodes': 1,
                                        'log_every': 50, 'threads': 1}},
        # 70-step episodes: the last one ends at 280, not at the budget's end, where its summary
        # could race the learner's final checkpoint.
        'sim': {'ros__parameters': {'horizon': 70}}}))
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                           '--out', str(out), '--no-progress', '--record'],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    counters = load_checkpoint(out / 'checkpoint.pt')['counters']
    bag = out / 'bag'
    # Read by the mcap library (the writer's) and by rosbags, decoded from the embedded
    # schemas alone.
    with open(next(bag.glob('*.mcap')), 'rb') as f:
        counts = {}
        for _, channel, _ in mcap.reader.make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    # The learner's counters: every transition of the budget once, re-sent ones beside them,
    # and the few its sims sent past the budget's end (lockstep lets them run max_lag ahead).
    rows, refused = transitions(bag, 4, 2)
    assert counters['received'] == 300 and 300 <= len(rows) <= 300 + 2 * 4
    assert counts['/transition'] == len(rows) + refused.get('duplicate', 0)
    assert set(refused) <= {'duplicate'}
    assert counts['/episode'] == counters['episodes'] == 4
    assert counts['/evaluation'] == 2 and counts['/observation'] >= 300
    assert counts['/action'] >= 300 and counts['/learner_status'] > 0, counts
    replay = load_arrays(out / 'replay.npz')
    np.testing.assert_array_equal(np.stack([r[0] for r in rows[:300]]), replay['obs'])
    np.testing.assert_array_equal(np.stack([r[1] for r in rows[:300]]), replay['action'])
    np.testing.assert_array_equal(np.array([r[5] for r in rows[:300]]), replay['phase'])
    # ... and fills a new run's buffer with exactly those transitions before it trains.
    from dexr_ros.core.config import AgentConfig, RunConfig, TD3Config
    from dexr_ros.runners.train import PopulationTrainer
    cfg = RunConfig(task='PointMaze-MediumUMaze', steps=100, start_steps=50, eval_every=0,
                    eval_episodes=0, threads=1,
                    agent=AgentConfig(algorithm='td3', td3=TD3Config(hidden=(8, 8))))
    trainer = PopulationTrainer([cfg], [tmp_path / 'warm'], progress=False, tensorboard=False,
                                replay_from=bag)
    n = len(rows)
    assert len(trainer.buffer) == n and trainer.buffer.capacity == n + 100
    np.testing.assert_array_equal(trainer.buffer.obs[0, :300], replay['obs'])
    np.testing.assert_array_equal(trainer.buffer.reward[0, :300], replay['reward'])
    trainer.train()
    assert len(trainer.buffer) == n + 100


@pytest.mark.ros
def test_the_learner_node_warm_starts_from_a_bag(tmp_path, ros_context):
    from dexr_ros.nodes.learner import LearnerNode
    from graph_helpers import overrides
    good = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i) for i in range(6)]
    bad = [transition_bytes(np.full(OBS, np.inf), np.zeros(ACT), n=9)]
    bag = write_bag(tmp_path / 'bag', good + bad)
    learner = LearnerNode(context=ros_context, parameter_overrides=overrides({
        'task': 'PointMaze-MediumUMaze', 'hidden': [8, 8], 'steps': 100, 'eval_every': 0,
        'run_dir': str(tmp_path / 'run'), 'replay_from': str(bag)}))
    try:
        assert len(learner.buffer) == 6 and learner.buffer.capacity == 106
        assert learner.received == 0        # offline data is not the run's env steps
        np.testing.assert_array_equal(learner.buffer.obs[:6, 0], np.arange(6))
    finally:
        learner.close()
        learner.destroy_node()


@pytest.mark.ros
def test_a_keyed_learner_takes_only_the_rows_its_runs_actors_tagged(tmp_path, ros_context):
    from dexr_ros.security.auth import Keyring, create_run_keys, write_actor_keys
    from dexr_ros.nodes.learner import LearnerNode
    from graph_helpers import overrides
    ours = write_actor_keys(create_run_keys(tmp_path / 'keys'), [0])
    other = write_actor_keys(create_run_keys(tmp_path / 'other'), [0])
    actor, forger = Keyring.from_dir(ours, 'actor', [0]), Keyring.from_dir(other, 'actor', [0])
    rows = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i, signer=actor)
            for i in range(4)]
    rows.insert(2, transition_bytes(np.full(OBS, 50.0), np.zeros(ACT), n=50, signer=forger))
    rows.insert(3, transition_bytes(np.full(OBS, 60.0), np.zeros(ACT), n=60))    # untagged
    bag = write_bag(tmp_path / 'bag', rows)
    common = {'task': 'PointMaze-MediumUMaze', 'hidden': [8, 8], 'steps': 100, 'eval_every': 0,
              'replay_from': str(bag)}
    for name, extra in (('own', {'key_dir': str(ours)}),              # this run's keys
                        ('given', {'replay_key_dir': str(ours)})):    # the recording run's
        learner = LearnerNode(context=ros_context, parameter_overrides=overrides(
            {**common, **extra, 'run_dir': str(tmp_path / name)}))
        try:
            assert len(learner.buffer) == 4, name
            np.testing.assert_array_equal(learner.buffer.obs[:4, 0], np.arange(4))
            # The node's check in the bag reader's terms: the two bad rows, by reason.
            got, refused = transitions(bag, OBS, ACT, learner.bag_tag_check(
                str(bag), extra.get('replay_key_dir', '')))
            assert len(got) == 4 and sum(refused.values()) == 2, refused
            assert any('does not match' in r for r in refused) and any(
                'no authentication tag' in r for r in refused)
            with pytest.raises(ValueError, match='replay_key_dir'):
                learner.bag_tag_check(str(bag), str(tmp_path / 'no-such-keys'))
        finally:
            learner.close()
            learner.destroy_node()


def test_train_replay_from_with_the_recording_runs_keys_takes_only_its_actors_rows(tmp_path,
                                                                                    capsys):
    from dexr_ros.security.auth import Keyring, create_run_keys, write_actor_keys
    from dexr_ros.train import main as train_main
    ours = write_actor_keys(create_run_keys(tmp_path / 'keys'), [0])
    other = write_actor_keys(create_run_keys(tmp_path / 'other'), [0])
    actor, forger = Keyring.from_dir(ours, 'actor', [0]), Keyring.from_dir(other, 'actor', [0])
    rows = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i, signer=actor)
            for i in range(5)]
    rows += [transition_bytes(np.full(OBS, 50.0), np.zeros(ACT), n=50, signer=forger),
             transition_bytes(np.full(OBS, 60.0), np.zeros(ACT), n=60)]          # untagged
    bag = str(write_bag(tmp_path / 'bag', rows))
    common = ['--task', 'PointMaze-MediumUMaze', '--algorithm', 'td3', '--hidden', '8', '8',
              '--steps', '60', '--start-steps', '50', '--eval-every', '0',
              '--eval-episodes', '0', '--no-progress', '--replay-from', bag]
    assert train_main(common + ['--out', str(tmp_path / 'form')]) == 0
    out = capsys.readouterr().out
    assert '7 transitions into the replay buffer' in out and 'form only' in out
    assert train_main(common + ['--out', str(tmp_path / 'keyed'),
                                '--replay-key-dir', str(ours)]) == 0
    out = capsys.readouterr().out
    assert '5 transitions into the replay buffer' in out and 'does not match' in out \
        and 'no authentication tag' in out and 'form only' not in out
    # Keys that are not there, and keys without a bag: one line each, no traceback.
    assert train_main(common + ['--out', str(tmp_path / 'x'),
                                '--replay-key-dir', str(tmp_path / 'none')]) != 0
    assert 'actors.key' in capsys.readouterr().err
    assert train_main(common[:-2] + ['--replay-key-dir', str(ours)]) != 0
    assert 'give the bag too' in capsys.readouterr().err


@pytest.mark.ros
def test_the_recorder_takes_in_what_is_sent_just_after_its_stop_signal(tmp_path, ros_context,
                                                                        spin_until):
    # The learner's last evaluation goes out just before the status that ends a run; a
    # recorder that closed on its stop signal at once lost it (fresh-clone CI).
    import signal
    import time

    from rclpy.node import Node
    from dexr_msgs.msg import EvaluationResult
    from dexr_ros.nodes import qos
    bag = tmp_path / 'bag'
    log_path = tmp_path / 'recorder.log'
    log = open(log_path, 'w')
    rec = subprocess.Popen([sys.executable, '-m', 'dexr_ros.nodes.recorder', '--ros-args',
                            '-p', f'bag_dir:={bag}', '-p', 'drain_quiet:=3.0',
                            '-p', 'topics:=[/evaluation=dexr_msgs/msg/EvaluationResult]'],
                           stdout=log, stderr=subprocess.STDOUT,
                           env=dict(os.environ, PYTHONUNBUFFERED='1'))
    node = Node('sender', context=ros_context)
    pub = node.create_publisher(EvaluationResult, '/evaluation', qos.EVENTS)
    spin_until(lambda: pub.get_subscription_count() == 1, 60, 'the recorder')
    try:
        rec.send_signal(signal.SIGINT)
        # The signal taken (its log line) before the message comes: 3 s of quiet asked.
        deadline = time.monotonic() + 30
        while 'stop signal taken' not in log_path.read_text():
            assert rec.poll() is None and time.monotonic() < deadline, log_path.read_text()
            time.sleep(0.05)
        pub.publish(EvaluationResult(env_steps=300, mean_return=1.5))
        assert rec.wait(timeout=30) == 0
    finally:
        if rec.poll() is None:
            rec.kill()
        node.destroy_node()
        log.close()
    got = [m.env_steps for _, _, m, _ in read_messages(bag)]
    assert got == [300]


def test_a_bag_on_a_full_disk_fails_in_one_line_and_reads_back_to_its_last_chunk(tmpfs):
    """Issue 42: the write the disk refuses raises WriteFailed naming the bag; closing it then
    raises nothing; what is on disk reads back, in order, up to its last complete chunk."""
    from dexr_ros.records.runio import WriteFailed
    disk = tmpfs('128k')
    writer = BagWriter(disk / 'bag', {'/transition': ('dexr_msgs/msg/Transition', qos_profile())},
                       chunk_size=4096)
    rows = [transition_bytes(np.full(OBS, i, np.float32), np.zeros(ACT), n=i)
            for i in range(5000)]
    with pytest.raises(WriteFailed, match='bag_0.mcap: No space left on device') as failed:
        for i, data in enumerate(rows):
            writer.write('/transition', data, 1_000_000_000 + i)
    assert '\n' not in str(failed.value)
    written = writer.counts['/transition']
    writer.close()
    back = [m.step for _, _, m, _ in read_messages(disk / 'bag')]
    assert 0 < len(back) < written and back == list(range(len(back))), (len(back), written)
