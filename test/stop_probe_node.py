"""Child process of test_spin: a node run by nodes/spin.run_node whose one callback is long
(it announces its start on `probe`) and whose close() says on `probe` whether that callback ran
to its end."""
import sys
import time

from rclpy.node import Node
from std_msgs.msg import String

from dexr_ros.nodes.spin import run_node


class StopProbe(Node):
    def __init__(self):
        super().__init__('stop_probe')
        self.pub = self.create_publisher(String, 'probe', 10)
        self.finished = False
        self.timer = self.create_timer(0.5, self.long_callback)

    def long_callback(self):
        # Wait for the test's listener: 'busy' is volatile, and a publish before discovery has
        # matched the subscription is lost (a loaded host took over 0.5 s: the test timed out).
        if self.pub.get_subscription_count() == 0:
            return
        self.timer.cancel()
        self.pub.publish(String(data='busy'))
        end = time.monotonic() + 1.5
        while time.monotonic() < end:      # Python bytecode all along: a signal may land here
            time.sleep(0.01)
        self.finished = True

    def close(self):
        self.pub.publish(String(data=f'closed finished={self.finished}'))


if __name__ == '__main__':
    sys.exit(run_node(StopProbe))
