"""The Jazzy main() of every node: init, build, spin, and always close and shut down."""
import sys

import rclpy
from rclpy.executors import ExternalShutdownException


def run_node(factory, args=None):
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = factory()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ValueError as e:   # a bad parameter: one line that says which, not a traceback
        print(f'error: {e}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
    return code
