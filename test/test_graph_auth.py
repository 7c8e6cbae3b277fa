"""With the run's key, every message is signed: unauthenticated ones of every type are refused
and counted, training goes on, and the policy keeps the learner's real weights."""
import os

import numpy as np
import pytest
from dexr_msgs.msg import (Action, EpisodeSummary, LearnerStatus, Observation, PolicyWeights,
                           Transition)

from dexr_ros.core.serialization import pack
from dexr_ros.nodes import qos
from dexr_ros.nodes.auth import AuthError, Signer, create_key_file, load_key
from dexr_ros.nodes.messages import to_f32, weights_fields
from graph_helpers import graph_with_forger

pytestmark = pytest.mark.ros


def test_key_files_are_private_and_checked(tmp_path):
    path = create_key_file(tmp_path / 'auth.key')
    assert os.stat(path).st_mode & 0o777 == 0o600
    assert len(load_key(path)) == 32
    os.chmod(path, 0o644)
    with pytest.raises(AuthError, match='readable by others'):
        load_key(path)


def test_a_tag_covers_every_field():
    signer = Signer(b'k' * 32)
    msg = signer.sign(PolicyWeights(version=3, run_id='r', data=to_f32(np.ones(5))))
    signer.check(msg)
    msg.data = to_f32(np.array([1, 1, 1, 1, 2.0]))
    with pytest.raises(AuthError, match='does not match'):
        signer.check(msg)
    with pytest.raises(AuthError, match='no authentication tag'):
        signer.check(Action())
    with pytest.raises(AuthError):                     # another run's key
        Signer(b'j' * 32).check(signer.sign(Action(actor_id=1)))


@pytest.fixture
def graph(ros_context, executor, tmp_path):
    key = create_key_file(tmp_path / 'auth.key')
    yield from graph_with_forger(ros_context, executor, tmp_path / 'run', key_file=key,
                                 learner_extra={'weights_every': 10})


def test_unsigned_messages_of_every_type_are_refused_and_training_goes_on(graph, spin_until):
    (learner, policy, sim), forger, actions = graph
    spin_until(lambda: learner.learner.updates > 20 and policy.version >= 1, 60.0,
               'training and signed weights')
    before = {k: v.clone() for k, v in policy.actors['ext'].state_dict().items()}
    pubs = {t: forger.create_publisher(T, t, q) for t, T, q in (
        ('observation', Observation, qos.STEP), ('action', Action, qos.STEP),
        ('transition', Transition, qos.TRANSITION), ('episode', EpisodeSummary, qos.EVENTS),
        ('learner_status', LearnerStatus, qos.STATUS),
        ('policy_weights', PolicyWeights, qos.WEIGHTS))}
    # Publish only once discovery has matched each forged publisher to its victim.
    spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 20.0,
               'the forger matched')
    obs = Observation(actor_id=0, episode=sim.episode, step=sim.step)
    obs.observation = to_f32(np.zeros(4))
    pubs['observation'].publish(obs)
    act = Action(actor_id=0, episode=sim.episode, step=sim.step)
    act.action = to_f32(np.zeros(2))
    pubs['action'].publish(act)
    tr = Transition(actor_id=0, actor_steps=int(learner.processed[0]) + 100_000)  # case 1
    tr.observation, tr.next_observation = to_f32(np.zeros(4)), to_f32(np.zeros(4))
    tr.action = to_f32(np.zeros(2))
    pubs['transition'].publish(tr)
    pubs['episode'].publish(EpisodeSummary(actor_id=0, episode=1))
    pubs['learner_status'].publish(LearnerStatus(run_id=learner.run_id, done=True,
                                                 trained_steps=10 ** 9))
    # case 2: the run's own run_id and a version far ahead, well-formed and checksummed
    forged = pack(learner.learner.actors(), version=2 ** 62)
    pubs['policy_weights'].publish(weights_fields(forged, PolicyWeights(run_id=learner.run_id)))

    def refused(node, what):
        return sum(n for k, n in node.reject.counts.items()
                   if k.startswith(what) and 'authentication' in k)
    spin_until(lambda: refused(policy, 'observation') and refused(sim, 'action')
               and refused(learner, 'transition') and refused(learner, 'episode')
               and refused(sim, 'learner_status') and refused(policy, 'policy_weights'),
               30.0, 'every forged message refused')
    assert policy.version < 2 ** 62 and learner.processed[0] < 100_000
    assert not learner.done
    updates, version = learner.learner.updates, policy.version
    spin_until(lambda: learner.learner.updates > updates + 30 and policy.version > version,
               60.0, 'training and real weights going on')
    after = policy.actors['ext'].state_dict()
    assert any(not np.array_equal(before[k], after[k]) for k in before)   # real updates land
