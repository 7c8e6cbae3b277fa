"""Deterministic sample of every dexr_msgs type, and a field-by-field comparison."""
import numpy as np

# Values chosen to catch truncation: counters beyond 32 bits, non-round floats, odd lengths.
BIG = 2 ** 40 + 7


def _floats(rng, n):
    return rng.standard_normal(n).astype(np.float32)


def _stamp(msg, seconds):
    msg.stamp.sec = seconds
    msg.stamp.nanosec = 123456789


def build_samples():
    """One message of each type, filled in every field with distinctive values."""
    from dexr_msgs.msg import (Action, EpisodeSummary, EvaluationResult, LearnerStatus,
                               Observation, PolicyWeights, Transition)
    rng = np.random.default_rng(1234)
    samples = {}

    m = Observation()
    _stamp(m, 11)
    m.actor_id, m.episode, m.step = 3, BIG, 999
    m.observation = _floats(rng, 27).tolist()
    samples['Observation'] = m

    m = Action()
    _stamp(m, 12)
    m.actor_id, m.episode, m.step = 4, BIG + 1, 998
    m.action = _floats(rng, 17).tolist()
    m.phase = Action.PHASE_INT
    m.policy_version = BIG + 2
    samples['Action'] = m

    m = Transition()
    _stamp(m, 13)
    m.actor_id, m.episode, m.step, m.actor_steps = 5, BIG + 3, 1000, BIG + 4
    m.observation = _floats(rng, 376).tolist()
    m.action = _floats(rng, 17).tolist()
    m.reward = -1.0 / 3.0
    m.next_observation = _floats(rng, 376).tolist()
    m.terminated, m.truncated = True, False
    m.phase = Transition.PHASE_INT
    m.policy_version = BIG + 5
    samples['Transition'] = m

    m = PolicyWeights()
    _stamp(m, 14)
    m.version, m.learner_updates = BIG + 6, BIG + 7
    m.run_id = 'run-ünïcode-ok'
    m.names = ['ext/net.0.weight', 'ext/net.0.bias', 'int/net.0.weight']
    m.ranks = [2, 1, 2]
    m.dims = [256, 11, 256, 256, 11]
    m.data = _floats(rng, 256 * 11 * 2 + 256).tolist()
    m.checksum = 'f' * 64
    samples['PolicyWeights'] = m

    m = LearnerStatus()
    _stamp(m, 15)
    m.transitions_received, m.transitions_rejected = BIG + 8, 17
    m.updates, m.trained_steps, m.weights_version = BIG + 9, BIG + 10, BIG + 11
    m.beta = 10000.5
    m.ext_critic_loss, m.int_critic_loss = 0.25, 0.125
    m.intrinsic_loss, m.intrinsic_reward_mean, m.updates_per_second = 0.5, 0.0625, 97.5
    m.run_id, m.done = 'r1', True
    m.actor_ids, m.actor_processed_steps = [0, 7], [BIG + 16, 3]
    m.transitions_lost = 2
    samples['LearnerStatus'] = m

    m = EpisodeSummary()
    _stamp(m, 16)
    m.actor_id, m.episode, m.actor_steps = 6, BIG + 12, BIG + 13
    m.episode_return, m.length, m.success = 123.456789, 1000, True
    m.ext_steps, m.switched = 77, True
    samples['EpisodeSummary'] = m

    m = EvaluationResult()
    _stamp(m, 17)
    m.env_steps, m.policy_version, m.episodes = BIG + 14, BIG + 15, 10
    m.mean_return, m.std_return = 3.25, 0.5
    m.success_rate, m.mean_length = 0.7, 612.3
    samples['EvaluationResult'] = m
    return samples


def differences(expected, received, prefix=''):
    """Fields of `received` that differ from `expected`, recursing into sub-messages."""
    diffs = []
    for field in expected.get_fields_and_field_types():
        a, b = getattr(expected, field), getattr(received, field)
        name = prefix + field
        if hasattr(a, 'get_fields_and_field_types'):
            diffs += differences(a, b, name + '.')
        elif isinstance(a, (list, tuple)) or hasattr(a, 'typecode') or isinstance(a, np.ndarray):
            if list(a) != list(b) and not (len(a) == len(b) and np.array_equal(np.asarray(a),
                                                                               np.asarray(b))):
                diffs.append(name)
        elif a != b:
            diffs.append(name)
    return diffs
