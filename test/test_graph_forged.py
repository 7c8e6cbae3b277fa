"""Forged inputs are refused, counted and logged, and the graph keeps running."""
import dataclasses

import numpy as np
import pytest
from dexr_msgs.msg import Action, LearnerStatus, PolicyWeights, Transition

from dexr_ros.core.serialization import compute_checksum, pack
from dexr_ros.nodes import qos
from dexr_ros.nodes.messages import to_f32, weights_fields
from graph_helpers import graph_with_forger

pytestmark = pytest.mark.ros


@pytest.fixture
def graph(ros_context, executor, tmp_path):
    # Unsigned: these forgeries test the checks behind the signatures (test_graph_auth signs).
    yield from graph_with_forger(ros_context, executor, tmp_path / 'run', key_dir=None,
                                 learner_extra={'weights_every': 1000})


def keeps_running(actions, spin_until, more=30):
    n = len(actions)
    spin_until(lambda: len(actions) >= n + more, 30.0, f'{more} more actions')


def test_bad_actions_are_refused_and_stepping_goes_on(graph, spin_until):
    (learner, policy, sim), forger, actions = graph
    pub = forger.create_publisher(Action, 'action', 10)
    spin_until(lambda: len(actions) > 5, 30.0, 'the graph to run')
    steps_before = sim.actor_steps
    for bad in ([0.1], [np.nan, 0.0], [np.inf, 0.0], [50.0, 0.0]):
        msg = Action(actor_id=0, episode=sim.episode, step=sim.step, phase=0)
        msg.action = to_f32(bad)
        pub.publish(msg)
    spin_until(lambda: sim.reject.total >= 4, 20.0, 'the sim to refuse 4 forged actions')
    reasons = ' '.join(sim.reject.last.values())
    assert 'expected 2' in reasons and 'NaN or inf' in reasons and 'bounds' in reasons
    keeps_running(actions, spin_until)
    assert sim.actor_steps > steps_before


def test_forged_weights_are_refused_and_the_old_ones_kept(graph, spin_until):
    (learner, policy, sim), forger, actions = graph
    spin_until(lambda: policy.version >= 1, 20.0, 'the initial weights')
    pub = forger.create_publisher(PolicyWeights, 'policy_weights', qos.WEIGHTS)
    good = pack(learner.learner.actors(), version=policy.version + 100)
    before = {k: v.clone() for k, v in policy.actors['ext'].state_dict().items()}

    def send(packet):
        # One at a time: the weights topic keeps only the latest message (depth 1).
        n = policy.reject.total
        pub.publish(weights_fields(packet, PolicyWeights(run_id=policy.run_id)))
        spin_until(lambda: policy.reject.total > n or policy.version == packet.version, 20.0,
                   'the policy to judge the packet')

    bad_data = good.data.copy()
    bad_data[0] += 1.0
    send(dataclasses.replace(good, data=bad_data))                      # bad checksum
    small = pack({k: type(a)(a.net[0].in_features, a.net[-1].out_features, (8, 8),
                             a.max_action.numpy()) for k, a in policy.actors.items()},
                 version=policy.version + 101)
    send(small)                                                          # wrong shapes
    old = dataclasses.replace(good, version=policy.version)
    send(dataclasses.replace(old, checksum=compute_checksum(
        old.version, old.names, old.shapes, old.data)))                  # not newer
    spin_until(lambda: policy.reject.total >= 3, 20.0, 'three refusals')
    reasons = ' '.join(policy.reject.last.values())
    assert 'checksum' in reasons and 'shape' in reasons and 'not newer' in reasons
    after = policy.actors['ext'].state_dict()
    assert all(np.array_equal(before[k], after[k]) for k in before)
    keeps_running(actions, spin_until)
    # A well-formed newer packet is still accepted afterwards.
    send(good)
    assert policy.version == good.version


def test_bad_transitions_are_refused_and_counted(graph, executor, spin_until):
    (learner, policy, sim), forger, actions = graph
    statuses = []
    forger.create_subscription(LearnerStatus, 'learner_status', statuses.append, 10)
    pub = forger.create_publisher(Transition, 'transition', 10)
    spin_until(lambda: len(actions) > 5, 30.0, 'the graph to run')
    msg = Transition(actor_id=99, actor_steps=1, reward=float('nan'))
    msg.observation = to_f32(np.zeros(4))
    msg.next_observation = to_f32(np.zeros(4))
    msg.action = to_f32(np.zeros(2))
    pub.publish(msg)
    msg2 = Transition(actor_id=98, actor_steps=1, reward=0.0)
    msg2.observation = to_f32(np.zeros(3))
    msg2.next_observation = to_f32(np.zeros(4))
    msg2.action = to_f32(np.zeros(2))
    pub.publish(msg2)
    spin_until(lambda: statuses and statuses[-1].transitions_rejected >= 2, 20.0,
               'two rejected transitions in the status')
    assert 99 not in learner.processed and 98 not in learner.processed
    keeps_running(actions, spin_until)


def _transition(actor_id, actor_steps):
    msg = Transition(actor_id=actor_id, actor_steps=actor_steps, reward=0.0)
    msg.observation = to_f32(np.zeros(4))
    msg.next_observation = to_f32(np.zeros(4))
    msg.action = to_f32(np.zeros(2))
    return msg


def test_a_far_future_step_and_an_unknown_actor_are_refused_and_training_goes_on(
        graph, spin_until):
    (learner, policy, sim), forger, actions = graph
    pub = forger.create_publisher(Transition, 'transition', 10)
    spin_until(lambda: learner.learner.updates > 5, 60.0, 'training to start')
    # 1: a well-formed transition for the real actor 0, 100000 steps ahead.
    pub.publish(_transition(0, int(learner.processed[0]) + 100_000))
    # 5: a well-formed transition from an actor id this run never started.
    pub.publish(_transition(5, 1))
    spin_until(lambda: learner.reject.total >= 2, 20.0, 'both refused')
    reasons = ' '.join(learner.reject.last.values())
    assert 'jumped from step' in reasons and 'actor id 5 is not one of' in reasons
    assert 5 not in learner.processed and learner.lost <= 3
    updates = learner.learner.updates
    keeps_running(actions, spin_until)
    spin_until(lambda: learner.learner.updates > updates + 20, 30.0, 'training to go on')
    assert learner.processed[0] < 100_000


def test_weights_far_ahead_are_refused_and_a_frozen_policy_recovers(ros_context, executor,
                                                                    spin_until, tmp_path):
    """A version 2^62 froze a policy for good (it refused every real update as not newer).
    Now: far ahead of the learner's status it is refused; and a policy holding a version the
    learner never made takes the learner's back after RESYNC_AFTER refused updates."""
    from dexr_ros.nodes.policy import RESYNC_AFTER
    for nodes, forger, actions in graph_with_forger(ros_context, executor, tmp_path / 'run',
                                                    key_dir=None,
                                                    learner_extra={'weights_every': 2}):
        learner, policy, sim = nodes
        spin_until(lambda: policy.status_version is not None and policy.version >= 2, 60.0,
                   'training, weights and a learner status')
        pub = forger.create_publisher(PolicyWeights, 'policy_weights', qos.WEIGHTS)
        spin_until(lambda: pub.get_subscription_count() > 0, 20.0, 'the forger matched')
        n = policy.reject.total
        pub.publish(weights_fields(pack(learner.learner.actors(), version=2 ** 62),
                                   PolicyWeights(run_id=learner.run_id)))
        spin_until(lambda: policy.reject.total > n, 20.0, 'the forgery judged')
        assert policy.version < 2 ** 62
        assert any('runs ahead' in k for k in policy.reject.counts)
        # As if a forgery had been taken before any status arrived:
        policy.version, policy.status_version = 2 ** 62, None
        spin_until(lambda: policy.resyncs == 1, 60.0, 'the policy to take the learner back')
        assert policy.version < 2 ** 62 and policy.version <= learner.version
        assert policy.stale_in_a_row == 0
        refused = sum(c for k, c in policy.reject.counts.items() if 'not newer' in k)
        assert refused >= RESYNC_AFTER - 1
        version = policy.version
        spin_until(lambda: policy.version > version, 30.0, 'updates to flow again')


def test_an_implausible_reward_under_the_actors_own_id_is_refused(graph, spin_until):
    """A host may lie about its own actor, but not with a reward no step of the task can
    give (issue 42): 1e30 on the sparse maze would blow up both critics for every member."""
    (learner, policy, sim), forger, actions = graph
    pub = forger.create_publisher(Transition, 'transition', 10)
    spin_until(lambda: learner.learner.updates > 5, 60.0, 'training to start')
    for reward in (1e30, -2.0):
        msg = _transition(0, int(learner.processed[0]) + 1)
        msg.reward = reward
        pub.publish(msg)
    spin_until(lambda: learner.reject.total >= 2, 20.0, 'both refused')
    reasons = ' '.join(learner.reject.last.values())
    assert 'outside the task bound +-1' in reasons, reasons
    assert np.abs(learner.buffer.reward[:learner.buffer.size]).max() <= 1.0
    updates = learner.learner.updates
    keeps_running(actions, spin_until)
    spin_until(lambda: learner.learner.updates > updates + 20, 30.0, 'training to go on')
