"""The Jazzy main() of every node: init, build, spin, and always close and shut down."""
import sys

import rclpy
from rclpy.exceptions import ParameterException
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
    except (ValueError, ParameterException) as e:
        # A bad parameter: one line that says which, not a traceback.
        print(f'error: {type(e).__name__}: {e}', file=sys.stderr, flush=True)
        code = 2
    finally:
        if node is not None:
            try:
                node.close()
            finally:
                node.destroy_node()
        rclpy.try_shutdown()
    return code
