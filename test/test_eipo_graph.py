"""EIPO through the ROS graph: the on-policy learner node, actors that act only with the
current weights version, stale transitions counted and never trained on."""
import csv

import numpy as np
import pytest
import rclpy
import yaml
from dexr_msgs.msg import Action, Transition

from dexr_ros.nodes.messages import to_f32
from dexr_ros.records.checkpoints import load_checkpoint
from graph_helpers import close_nodes, overrides
from test_bringup import processes_mentioning, run_bringup

pytestmark = pytest.mark.ros

TASK = 'PointMaze-MediumUMaze'      # obs 4, action 2


def test_eipo_trains_through_the_bringup_with_two_actors(tmp_path, ros_context, executor,
                                                         spin_until):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': TASK, 'algorithm': 'eipo', 'hidden': [16, 16],
                                        'steps': 1024, 'rollout_steps': 16, 'eval_every': 512,
                                        'eval_episodes': 1, 'threads': 1}},
        'policy': {'ros__parameters': {'truncation_p': 0.05}},
        'sim': {'ros__parameters': {'horizon': 60, 'max_lag': 2}}}))
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    actions = {0: [], 1: []}
    for i in (0, 1):
        probe.create_subscription(Action, f'/actor_{i}/action', actions[i].append, 100)
    code, output = run_bringup(spin_until, config, out, '--actors', '2')
    assert code == 0, output[-3000:]
    # The TD3 family's truncation schedule does nothing for eipo: said, in one line.
    assert 'eipo has no' in output and 'policy.truncation_p' in output

    ckpt = load_checkpoint(out / 'checkpoint.pt')
    assert ckpt['env_steps'] == 1024
    assert ckpt['learner']['updates'] == 1024 // (2 * 16)      # one update per full rollout
    assert ckpt['counters']['stale'] == 0
    evals = list(csv.DictReader(open(out / 'evaluations.csv')))
    assert [int(r['env_steps']) for r in evals] == [512, 1024]

    for i in (0, 1):
        # What the probe heard: it may join late on a loaded machine, so the run is long
        # enough (32 rollouts) for it to hear many.
        got = actions[i]
        assert len(got) >= 32
        per_version = {}
        for a in got:
            per_version[a.policy_version] = per_version.get(a.policy_version, 0) + 1
            sample, action = np.asarray(a.sample), np.asarray(a.action)
            assert sample.shape == (2,)
            np.testing.assert_allclose(action, np.clip(sample, -1.0, 1.0), atol=1e-6)
        # The on-policy rule: the learner's weights only (never version 0), and no more
        # actions per version than the actor's share of a rollout.
        assert 0 not in per_version
        assert max(per_version.values()) <= 16
        assert len(per_version) >= 2
    assert not processes_mentioning(str(out))
    probe.destroy_node()


def _transition(actor_steps, version, rng):
    # The maze's sparse reward, 0 or 1: anything else is refused as no step of it (issue 42).
    msg = Transition(actor_id=0, actor_steps=actor_steps, step=actor_steps - 1,
                     reward=float(rng.random() < 0.1), policy_version=version)
    msg.observation = to_f32(rng.normal(size=4))
    msg.next_observation = to_f32(rng.normal(size=4))
    sample = rng.normal(size=2)
    msg.action = to_f32(np.clip(sample, -1, 1))
    msg.sample = to_f32(sample)
    return msg


def _learner_and_feeder(tmp_path, ros_context, executor, spin_until, **extra):
    """An on-policy learner (1 actor, 8-step rollouts) and a node publishing transitions."""
    from dexr_ros.nodes.onpolicy_learner import OnPolicyLearnerNode
    learner = OnPolicyLearnerNode(context=ros_context, parameter_overrides=overrides({
        'task': TASK, 'algorithm': 'eipo', 'hidden': [8, 8], 'steps': 0, 'eval_every': 0,
        'rollout_steps': 8, 'run_dir': str(tmp_path / 'run'), **extra}))
    feeder = rclpy.create_node('feeder', context=ros_context)
    executor.add_node(learner)
    executor.add_node(feeder)
    pub = feeder.create_publisher(Transition, 'transition', 256)
    spin_until(lambda: pub.get_subscription_count() > 0, 10.0, 'the learner to subscribe')
    return learner, feeder, pub


def test_stale_transitions_are_counted_and_a_rollout_that_cannot_fill_is_cut(
        tmp_path, ros_context, executor, spin_until):
    learner, feeder, pub = _learner_and_feeder(tmp_path, ros_context, executor, spin_until,
                                               rollout_timeout=0.5)
    try:
        rng = np.random.default_rng(0)
        assert learner.version == 1                      # its initial weights are out
        # Three steps acted with weights older than the learner's: counted, not trained on.
        for t in range(1, 4):
            pub.publish(_transition(t, 0, rng))
        spin_until(lambda: learner.received == 3, 10.0, 'three transitions')
        assert learner.stale == 3 and learner.learner.updates == 0
        # Then a full share with the current version: exactly one update, the next version out.
        for t in range(4, 12):
            pub.publish(_transition(t, 1, rng))
        spin_until(lambda: learner.learner.updates == 1, 20.0, 'the rollout update')
        assert learner.version == 2 and learner.stale == 3
        # A step of version 2 is lost (never sent); five arrive, then nothing: after the timeout
        # the update runs on the five, and the learner does not wait for ever.
        for t in range(13, 18):
            pub.publish(_transition(t, 2, rng))
        spin_until(lambda: learner.learner.updates == 2, 20.0, 'the cut rollout update')
        assert learner.lost == 1 and learner.stale == 3 and learner.version == 3
        rows = list(csv.DictReader(open(tmp_path / 'run' / 'train.csv')))
        assert [int(r['env_steps']) for r in rows] == [11, 16]
    finally:  # a failure must not leave a learner on the topic for the next tests
        close_nodes((learner, feeder))


def test_a_learner_restarted_without_a_checkpoint_takes_actors_that_ran_on(
        tmp_path, ros_context, executor, spin_until):
    """A learner killed before its first checkpoint starts afresh while its sims go on counting:
    an actor's first step sets the baseline (the gap is lost data), later jumps are refused."""
    learner, feeder, pub = _learner_and_feeder(tmp_path, ros_context, executor, spin_until)
    try:
        rng = np.random.default_rng(0)
        pub.publish(_transition(355, 1, rng))
        spin_until(lambda: learner.received == 1, 10.0, 'the first transition')
        assert learner.processed[0] == 355 and learner.lost == 354
        pub.publish(_transition(355 + 1000, 1, rng))
        spin_until(lambda: learner.reject.total == 1, 10.0, 'the jump refused')
        assert learner.processed[0] == 355
        assert 'jumped from step 355' in ' '.join(learner.reject.last.values())
    finally:
        close_nodes((learner, feeder))
