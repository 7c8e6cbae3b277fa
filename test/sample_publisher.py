"""Child process of test_messages: publishes one sample of every message type, then idles."""
import sys

import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from msg_samples import build_samples


def main():
    rclpy.init()
    node = rclpy.create_node('sample_publisher')
    # Transient-local: the subscriber in the other process may join later and still get them.
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    keep = []
    for name, msg in build_samples().items():
        pub = node.create_publisher(type(msg), 'samples/' + name.lower(), qos)
        pub.publish(msg)
        keep.append(pub)
    print('published', flush=True)
    try:
        rclpy.spin(node)  # stays until the test terminates it
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
