"""Child process of test_graph_flood: N forged or malformed messages per topic of the step
protocol, in bursts, as a host holding actor 0's key could send them, each with new values.

    python flood_publisher.py KEY_DIR RUN_ID N BURST
Prints one line per topic when matched, then 'flooded <seconds>' at the end.
"""
import sys
import time

import numpy as np
import rclpy
from dexr_msgs.msg import (Action, EpisodeSummary, LearnerStatus, Observation, PolicyWeights,
                           Transition)

from dexr_ros.nodes import qos
from dexr_ros.security.auth import Keyring
from dexr_ros.nodes.messages import to_f32

TOPICS = (('observation', Observation, qos.STEP), ('action', Action, qos.STEP),
          ('transition', Transition, qos.TRANSITION), ('episode', EpisodeSummary, qos.EVENTS),
          ('learner_status', LearnerStatus, qos.STATUS),
          ('policy_weights', PolicyWeights, qos.WEIGHTS))


def forged(topic, i, run_id, actor0, rng):
    """Message i of a topic: in turn unsigned, a random tag, and a tag of actor 0's key on
    what it may not say (actor 1's data; the learner's messages); values new every time."""
    kind = i % 3
    if topic == 'observation':
        msg = Observation(actor_id=kind % 2, episode=i, step=i % 1000)
        msg.observation = to_f32(rng.normal(size=4))
    elif topic == 'action':
        msg = Action(actor_id=kind % 2, episode=i, step=i % 1000)
        msg.action = to_f32(rng.normal(size=2 + i % 2))
    elif topic == 'transition':
        msg = Transition(actor_id=1 if kind == 2 else 0, actor_steps=10 ** 6 + i,
                         reward=float(rng.normal()))
        msg.observation = msg.next_observation = to_f32(rng.normal(size=4))
        msg.action = to_f32(rng.uniform(-1, 1, size=2))
    elif topic == 'episode':
        msg = EpisodeSummary(actor_id=1 if kind == 2 else 0, episode=i,
                             episode_return=float(rng.normal()))
    elif topic == 'learner_status':
        msg = LearnerStatus(run_id=run_id, done=True, trained_steps=10 ** 9 + i,
                            weights_version=2 ** 40 + i)
    else:
        msg = PolicyWeights(run_id=run_id, version=2 ** 40 + i, data=to_f32(rng.normal(size=8)))
    msg.stamp.sec = int(time.time()) + 3600            # from the future, so no replay guard
    if kind == 1:
        msg.auth_tag = rng.integers(0, 256, size=32).astype(np.uint8).tolist()
    elif kind == 2:
        template = Transition(actor_id=0)            # actor 0's key, on what it may not say
        msg.auth_tag = actor0.sign(template).auth_tag
    return msg


def main():
    key_dir, run_id, n, burst = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node('flooder')
    actor0 = Keyring.from_dir(key_dir, 'actor', [0])
    rng = np.random.default_rng(0)
    pubs = {t: node.create_publisher(T, t, q) for t, T, q in TOPICS}
    deadline = time.monotonic() + 60
    while not all(p.get_subscription_count() > 0 for p in pubs.values()):
        if time.monotonic() > deadline:
            print('not matched', flush=True)
            return 1
        time.sleep(0.1)
    print('matched', flush=True)
    t0 = time.monotonic()
    for start in range(0, n, burst):
        for topic, pub in pubs.items():
            for i in range(start, min(n, start + burst)):
                pub.publish(forged(topic, i, run_id, actor0, rng))
        time.sleep(0.05)
    print(f'flooded {time.monotonic() - t0:.2f}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
