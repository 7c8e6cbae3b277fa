"""The Jazzy main() of every node: init, build, spin, and always close and shut down."""
import signal
import sys
import time

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions


def run_node(factory, args=None, spin=None):
    """spin(node, stop): how the node runs, default rclpy.spin. A spin of its own handles the
    stop signals itself: rclpy's handlers, which shut the context down at once, are not
    installed; SIGINT and SIGTERM append their time to `stop` (from before the node exists,
    and SIGINT too: a node started in the background by a script inherits it ignored)."""
    stop = []
    if spin is not None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop or stop.append(time.monotonic()))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO if spin else
               SignalHandlerOptions.ALL)
    node = None
    code = 0
    try:
        node = factory()
        if spin is None:
            rclpy.spin(node)
        else:
            spin(node, stop)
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
