"""With the run's keys, every message is signed: unsigned ones of every type, forgeries by a host
that holds an actor's key, and replays of genuine messages are all refused and counted, while
training goes on and the policy keeps the learner's real weights."""
import os
import time

import numpy as np
import pytest
from dexr_msgs.msg import (Action, EpisodeSummary, EvaluationResult, LearnerStatus, Observation,
                           PolicyWeights, Transition)

from dexr_ros.core.serialization import pack
from dexr_ros.nodes import qos
from dexr_ros.security.auth import (AuthError, Keyring, create_run_keys, load_key,
                                 write_actor_keys)
from dexr_ros.nodes.messages import to_f32, weights_fields
from graph_helpers import graph_with_forger

pytestmark = pytest.mark.ros

TOPICS = (('observation', Observation, qos.STEP), ('action', Action, qos.STEP),
          ('transition', Transition, qos.TRANSITION), ('episode', EpisodeSummary, qos.EVENTS),
          ('learner_status', LearnerStatus, qos.STATUS),
          ('policy_weights', PolicyWeights, qos.WEIGHTS))


@pytest.fixture
def keys(tmp_path):
    return write_actor_keys(create_run_keys(tmp_path / 'keys'), [0, 1])


def stamped(msg, sec):
    msg.stamp.sec = sec
    return msg


def test_key_files_are_private_and_checked(keys):
    for name in ('learner.key', 'actors.key', 'actor-0.key'):
        assert os.stat(keys / name).st_mode & 0o777 == 0o600
        assert len(load_key(keys / name)) == 32
    os.chmod(keys / 'actor-0.key', 0o640)
    with pytest.raises(AuthError, match='readable by others'):
        Keyring.from_dir(keys, 'actor', [0])
    os.chmod(keys / 'learner.pub', 0o666)      # whoever can write it chooses whom nodes trust
    with pytest.raises(AuthError, match='writable by others'):
        load_key(keys / 'learner.pub', public=True)
    os.chmod(keys / 'learner.pub', 0o644)
    other = create_run_keys(keys.parent / 'other')
    (keys / 'learner.pub').write_text((other / 'learner.pub').read_text())
    with pytest.raises(AuthError, match='not one key pair'):
        Keyring.from_dir(keys, 'learner')
    with pytest.raises(AuthError, match='actor-7.key'):
        Keyring.from_dir(keys, 'actor', [7])


def test_only_the_learner_signs_its_messages_and_each_actor_only_its_own(keys, tmp_path):
    learner = Keyring.from_dir(keys, 'learner')
    actor0 = Keyring.from_dir(keys, 'actor', [0])
    weights = learner.sign(PolicyWeights(version=3, run_id='r', data=to_f32(np.ones(5))))
    actor0.verify(weights)
    weights.data = to_f32(np.array([1, 1, 1, 1, 2.0]))
    with pytest.raises(AuthError, match="learner's key"):
        actor0.verify(weights)                     # every field is covered
    with pytest.raises(AuthError, match='only the learner signs'):
        actor0.sign(PolicyWeights(version=2 ** 62))
    # A host with actor 0's key: it cannot make a tag the learner accepts for actor 1 ...
    forged = Transition(actor_id=1)
    forged.auth_tag = actor0.sign(Transition(actor_id=0)).auth_tag
    with pytest.raises(AuthError, match="actor 1's key"):
        learner.verify(forged)
    with pytest.raises(AuthError, match='no key for actor 1'):
        actor0.sign(Transition(actor_id=1))
    learner.verify(actor0.sign(Transition(actor_id=0)))
    # ... nor a learner signature out of an actor tag, and another run's keys match nothing.
    hmac_weights = PolicyWeights(version=2 ** 62)
    hmac_weights.auth_tag = actor0.sign(Action(actor_id=0)).auth_tag
    with pytest.raises(AuthError):
        actor0.verify(hmac_weights)
    other = write_actor_keys(create_run_keys(tmp_path / 'other'), [0])
    with pytest.raises(AuthError):
        learner.verify(Keyring.from_dir(other, 'actor', [0]).sign(Action(actor_id=0)))
    with pytest.raises(AuthError, match='no authentication tag'):
        learner.verify(Action())


def test_a_replayed_message_of_every_type_is_refused(keys):
    learner, actor = Keyring.from_dir(keys, 'learner'), Keyring.from_dir(keys, 'actor', [0])
    monitor = Keyring.from_dir(keys, 'monitor')
    for signer, receiver, make in (
            (actor, actor, lambda: Observation(actor_id=0)),
            (actor, actor, lambda: Action(actor_id=0)),
            (actor, learner, lambda: Transition(actor_id=0)),
            (actor, learner, lambda: EpisodeSummary(actor_id=0)),
            (learner, actor, lambda: LearnerStatus(run_id='r')),
            (learner, actor, lambda: PolicyWeights(run_id='r')),
            (learner, monitor, lambda: EvaluationResult(env_steps=5))):
        first = signer.sign(stamped(make(), 10))
        receiver.check(first)
        with pytest.raises(AuthError, match='replayed'):
            receiver.check(first)                          # the same message again
        with pytest.raises(AuthError, match='replayed'):
            receiver.check(signer.sign(stamped(make(), 9)))   # an older one
        receiver.check(signer.sign(stamped(make(), 11)))
    # Each actor's stream is its own: actor 1's first message is not a replay of actor 0's.
    learner.check(Keyring.from_dir(keys, 'actor', [1]).sign(
        stamped(Transition(actor_id=1), 10)))


@pytest.fixture
def graph(ros_context, executor, keys, tmp_path):
    yield from graph_with_forger(ros_context, executor, tmp_path / 'run', key_dir=keys,
                                 learner_extra={'weights_every': 10, 'actors': 2})


def refused(node, what, reason):
    return sum(n for k, n in node.reject.counts.items()
               if k.startswith(what) and reason in k)


def forger_publishers(forger, spin_until):
    pubs = {t: forger.create_publisher(T, t, q) for t, T, q in TOPICS}
    # Publish only once discovery has matched each forged publisher to its victim.
    spin_until(lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), 20.0,
               'the forger matched')
    return pubs


def test_forgeries_and_replays_are_refused_and_training_goes_on(graph, keys, spin_until):
    (learner, policy, sim), forger, actions = graph
    captured = {}
    for topic, T, q in TOPICS:                  # genuine traffic, captured off the wire
        forger.create_subscription(T, topic, lambda m, t=topic: captured.setdefault(t, m), q)
    spin_until(lambda: learner.learner.updates > 20 and policy.version >= 1
               and len(captured) == len(TOPICS), 60.0, 'training, weights and every topic')
    before = {k: v.clone() for k, v in policy.actors['ext'].state_dict().items()}
    pubs = forger_publishers(forger, spin_until)
    # 1. Unsigned messages of every type.
    obs = Observation(actor_id=0, episode=sim.episode, step=sim.step)
    obs.observation = to_f32(np.zeros(4))
    pubs['observation'].publish(obs)
    act = Action(actor_id=0, episode=sim.episode, step=sim.step)
    act.action = to_f32(np.zeros(2))
    pubs['action'].publish(act)
    tr = Transition(actor_id=0, actor_steps=int(learner.processed[0]) + 100_000)
    tr.observation, tr.next_observation = to_f32(np.zeros(4)), to_f32(np.zeros(4))
    tr.action = to_f32(np.zeros(2))
    pubs['transition'].publish(tr)
    pubs['episode'].publish(EpisodeSummary(actor_id=0, episode=1))
    pubs['learner_status'].publish(LearnerStatus(run_id=learner.run_id, done=True,
                                                 trained_steps=10 ** 9))
    spin_until(lambda: all(refused(n, w, 'authentication tag') for n, w in (
        (policy, 'observation'), (sim, 'action'), (learner, 'transition'),
        (learner, 'episode'), (sim, 'learner_status'))), 30.0, 'unsigned messages refused')
    # 2. What a host holding actor 0's key (and learner.pub) can make, and what passed before:
    # weights of the run's own run_id far ahead, tagged with its key ...
    actor0 = Keyring.from_dir(keys, 'actor', [0])
    forged = weights_fields(pack(learner.learner.actors(), version=2 ** 62),
                            PolicyWeights(run_id=learner.run_id))
    forged.stamp = forger.get_clock().now().to_msg()
    forged.auth_tag = actor0.sign(Action(actor_id=0)).auth_tag
    pubs['policy_weights'].publish(forged)
    # ... and actor 1's transitions with actor 0's key.
    tr1 = Transition(actor_id=1, actor_steps=1)
    tr1.observation, tr1.next_observation = to_f32(np.zeros(4)), to_f32(np.zeros(4))
    tr1.action = to_f32(np.zeros(2))
    tr1.stamp = forger.get_clock().now().to_msg()
    tr1.auth_tag = actor0.sign(Transition(actor_id=0)).auth_tag
    pubs['transition'].publish(tr1)
    spin_until(lambda: refused(policy, 'policy_weights', "learner's key")
               and refused(learner, 'transition', "actor N's key"), 30.0,
               'forgeries with an actor key refused')
    # 3. Genuine messages of every type, captured and published again (again every half
    # second until refused: on the depth-1 topics a genuine newer message can take the
    # replay's place in the receiver's queue before it is read).
    receivers = {'observation': policy, 'action': sim, 'transition': learner,
                 'episode': learner, 'learner_status': sim, 'policy_weights': policy}
    last_sent = [0.0]

    def replays_refused():
        pending = [t for t in captured if not refused(receivers[t], t, 'replayed')]
        if pending and time.monotonic() - last_sent[0] > 0.5:
            for topic in pending:
                pubs[topic].publish(captured[topic])
            last_sent[0] = time.monotonic()
        return not pending
    spin_until(replays_refused, 60.0, 'every replay refused')
    assert policy.version < 2 ** 62 and learner.processed[0] < 100_000
    assert 1 not in learner.processed and not learner.done
    updates, version = learner.learner.updates, policy.version
    spin_until(lambda: learner.learner.updates > updates + 30 and policy.version > version,
               60.0, 'training and real weights going on')
    after = policy.actors['ext'].state_dict()
    assert any(not np.array_equal(before[k], after[k]) for k in before)   # real updates land
