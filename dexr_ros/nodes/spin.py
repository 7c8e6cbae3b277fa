"""The Jazzy main() of every node: init, build, spin, and always close, flush and shut down."""
import signal
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from .exits import BAD_PARAMETERS, WRITE_FAILED

# How long a stopping node waits for its subscribers to acknowledge what it sent last. Fast DDS
# re-sends a sample its reader missed (a full shared-memory queue on a loaded host) on the
# writer's next heartbeat, every 3 s by default: a node gone before then loses it (the learner's
# final evaluation missed a bag so, in a CI run).
FLUSH_S = 5.0


def spin_while(node, going, poll_s=0.1):
    """Spin until going() is false (checked at least every poll_s) or the context ends."""
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while node.context.ok() and going():
            executor.spin_once(timeout_sec=poll_s)
    finally:
        executor.remove_node(node)


def spin_until_stopped(node, stop):
    spin_while(node, lambda: not stop)


def flush(node, timeout_s=FLUSH_S):
    """Wait (one deadline for all) until every subscriber acknowledged each publisher's data."""
    deadline = time.monotonic() + timeout_s
    for pub in list(node.publishers):
        left = deadline - time.monotonic()
        if left <= 0 or not pub.wait_for_all_acked(Duration(seconds=left)):
            node.get_logger().warning(f'{pub.topic_name}: what was sent last is not '
                                      f'acknowledged by every subscriber after {timeout_s:g} s')


def _write_failed(error):
    """A full disk: one line and WRITE_FAILED; the files on disk are the last good ones
    (written atomically). Any other OSError is a bug and goes up with its traceback. (runio is
    imported only here: a node that never writes a run file need not load it.)"""
    from ..records.runio import WriteFailed
    if not isinstance(error, WriteFailed):
        raise error
    try:          # (its log may be on the full disk too: the exit code says it all the same)
        print(f'error: {error}; the node stopped, its run directory keeps its last good '
              'checkpoint (free space, then bringup --resume)', file=sys.stderr, flush=True)
    except OSError:
        pass
    return WRITE_FAILED


def run_node(factory, args=None, spin=spin_until_stopped):
    """spin(node, stop): how the node runs until a stop signal appends its time to `stop`.
    rclpy's signal handlers are not installed: they shut the context down at once, and a node
    could then neither finish what it sends last (the deploy node's safe command, the learner's
    final evaluation) nor be stopped cleanly (a KeyboardInterrupt raised inside rclpy's C++
    calls came out as a RuntimeError). Ours are installed before the node exists, SIGINT too:
    a node started in the background by a script inherits it ignored."""
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop or stop.append(time.monotonic()))
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    code = 0
    try:
        node = factory()
        spin(node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException) as e:
        # A bad parameter: one line that says which, not a traceback.
        print(f'error: {type(e).__name__}: {e}', file=sys.stderr, flush=True)
        code = BAD_PARAMETERS
    except OSError as e:
        code = _write_failed(e)
    finally:
        try:
            if node is not None:
                try:
                    node.close()      # (its last checkpoint, the bag's end: they may not fit)
                    if rclpy.ok(context=node.context):
                        flush(node)
                except OSError as e:
                    failed = _write_failed(e)     # (any other OSError goes up, a bug)
                    code = code or failed
                finally:
                    node.destroy_node()
        finally:
            rclpy.try_shutdown()
    return code
