"""recorder node: the run's topics into a rosbag2 bag (MCAP), as the graph trains.

It subscribes to each topic raw (the serialized cdr bytes, never deserialized here, so
recording costs a copy per message) and appends them to records/bags.BagWriter: chunked MCAP
with each message's ros2msg schema and the topic's offered QoS, and a metadata.yaml that is
refreshed every couple of seconds, so a bag cut short by a crash is readable up to its last
complete chunk. `topics` lists 'name=pkg/msg/Type' (the bringup fills it for the run). On a
stop signal it takes in what is still on its way before it closes the bag; the bringup stops
it after every other node.
"""
import importlib
import time
from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from ..records.bags import BagWriter, qos_profile
from . import qos
from .params import float_param, str_param
from .spin import run_node, spin_while

# The graph's topics and how they are offered (nodes/qos.py), as rosbag2 records them.
QOS = {'observation': qos.STEP, 'action': qos.STEP, 'transition': qos.TRANSITION,
       'episode': qos.EVENTS, 'evaluation': qos.EVENTS, 'learner_status': qos.STATUS,
       'policy_weights': qos.WEIGHTS, 'diagnostics': qos.EVENTS}


RECORD_DEPTH = 10_000
# After a stop signal the recorder goes on taking what is already on its way (the learner's
# final evaluation, published just before the status that ends the run, was lost in a loaded
# CI run when the recorder closed at once): until the topics are quiet `drain_quiet` seconds
# (a parameter, default 0.5), or at most DRAIN_MAX seconds.
DRAIN_MAX = 5.0


def _message_class(type_name):
    pkg, sub, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.{sub}'), name)


class RecorderNode(Node):
    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        from rcl_interfaces.msg import ParameterDescriptor, ParameterType
        self.bag_dir = str_param(self, 'bag_dir', '', 'where the bag goes (a new directory)')
        self.drain_quiet = float_param(self, 'drain_quiet', 0.5, 'after a stop signal, how '
                                       'long the topics must be quiet before the bag closes '
                                       f'(s; at most {DRAIN_MAX:g} s in all)', low=0.0,
                                       high=DRAIN_MAX, read_only=True)
        specs = self.declare_parameter('topics', [''], ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY, read_only=True,
            description="'name=pkg/msg/Type' of each topic to record")).value
        topics = {}
        for spec in specs:
            name, _, type_name = spec.partition('=')
            if not name or type_name.count('/') != 2:
                raise ValueError(f"topics entry {spec!r} is not 'name=pkg/msg/Type'")
            profile = QOS.get(name.rsplit('/', 1)[-1], qos.EVENTS)
            topics[name] = (type_name, profile)
        if not self.bag_dir or not topics:
            raise ValueError('the recorder needs bag_dir and at least one topic')
        base, n = self.bag_dir, 0
        while (Path(self.bag_dir) / 'metadata.yaml').exists():
            n += 1              # a restarted recorder: the next bag beside the first
            self.bag_dir = f'{base}.{n}'
        self.writer = BagWriter(self.bag_dir, {
            n: (t, qos_profile(reliable=p.reliability == ReliabilityPolicy.RELIABLE,
                               transient_local=p.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                               depth=p.depth)) for n, (t, p) in topics.items()})
        for name, (type_name, profile) in topics.items():
            # A deep queue of our own: a busy recorder must not lose what it was offered.
            deep = QoSProfile(depth=RECORD_DEPTH, reliability=profile.reliability,
                              durability=profile.durability, history=profile.history)
            self.create_subscription(_message_class(type_name), name,
                                     lambda data, n=name: self.on_message(n, data), deep,
                                     raw=True)
        self.last_message = time.monotonic()
        self.draining = False
        self.create_timer(1.0, self.writer.write_metadata)
        self.get_logger().info(f'recording {len(topics)} topics into {self.bag_dir}')

    def on_message(self, name, data):
        self.last_message = time.monotonic()
        self.writer.write(name, data, time.time_ns())

    def close(self):
        self.writer.close()


def spin_until_drained(node, stop):
    """Spin until a stop signal (its time in `stop`), then until the topics are quiet
    (drain_quiet, DRAIN_MAX)."""
    def going():
        if not stop:
            return True
        if not node.draining:
            node.draining = True     # said once: a user (and a test) sees the signal taken
            node.get_logger().info(f'stop signal taken: draining until {node.drain_quiet:g} s '
                                   'of quiet, then closing the bag')
        now = time.monotonic()
        quiet = now - max(node.last_message, stop[0])
        return quiet <= node.drain_quiet and now - stop[0] <= DRAIN_MAX
    spin_while(node, going)


def main(args=None):
    return run_node(RecorderNode, args, spin=spin_until_drained)


if __name__ == '__main__':
    raise SystemExit(main())
