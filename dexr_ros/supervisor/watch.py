"""The bringup's watch over a running graph: a small rclpy node that reads the learner's
signed status, evaluations and episodes, and the loop that restarts dead nodes, shows progress
and tells when the run is done."""
import collections
import math
import signal
import sys
import time

from ..nodes.exits import NO_RESTART
from .network import links_down


class Monitor:
    """A small rclpy node that watches learner status, evaluations and episodes."""

    def __init__(self, signer):
        import rclpy
        from dexr_msgs.msg import EpisodeSummary, EvaluationResult, LearnerStatus

        from ..security.auth import AuthError
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        # The bringup handles SIGINT/SIGTERM/SIGHUP itself (supervise): rclpy's handlers
        # would shut the context down under it and leave the children running.
        rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
        self.rclpy = rclpy
        self.node = rclpy.create_node('bringup')
        # One executor for the node's life (rclpy.spin_once adds and removes the node per call).
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self.handled = 0   # callbacks run (refused messages included): take_pending's progress
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        events = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.status = None
        self.last_eval = None
        self.episodes = 0
        self.refused = 0
        self.restarts = 0

        def verified(callback):
            # A forged status could say "done" and end the run: only the learner's count.
            def on_message(msg):
                self.handled += 1
                try:
                    signer.check(msg)
                except AuthError:
                    self.refused += 1
                    return
                callback(msg)
            return on_message
        self.node.create_subscription(LearnerStatus, '/learner_status',
                                      verified(self._on_status), latched)
        self.node.create_subscription(EvaluationResult, '/evaluation', verified(self._on_eval),
                                      events)
        self.node.create_subscription(EpisodeSummary, '/episode', verified(self._on_episode),
                                      events)

    def _on_status(self, msg):
        self.status = msg

    def _on_eval(self, msg):
        self.last_eval = msg

    def _on_episode(self, msg):
        self.episodes += 1

    def take_pending(self, limit=200):
        """Run the callbacks of what has arrived since the last call, without waiting. The
        monitor polls (POLL_SECONDS) instead of waking for every status the learner sends
        (one per transition): the status is latched at depth 1, so a poll sees the newest."""
        for _ in range(limit):
            before = self.handled
            self.executor.spin_once(timeout_sec=0)
            if self.handled == before:
                return

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown()


POLL_SECONDS = 0.25


class WindowRate:
    """A count's rate over the last `window` seconds of polls. The learner's own
    updates_per_second changes only every log_every updates: the progress line read 0 for the
    first minutes of a loaded run."""

    def __init__(self, window=10.0):
        self.window, self.marks = window, collections.deque()

    def add(self, t, count):
        if self.marks and count < self.marks[-1][1]:
            self.marks.clear()        # a learner restarted from its checkpoint counts from it
        self.marks.append((t, count))
        while len(self.marks) > 2 and t - self.marks[1][0] >= self.window:
            self.marks.popleft()
        t0, c0 = self.marks[0]
        return (count - c0) / (t - t0) if t > t0 else 0.0


def supervise(children, monitor, steps, progress, stop, respawn=0, links=frozenset()):
    """Run until done, a stop signal, or a child's death past `respawn` restarts of it.
    A dead sim or policy is started again; a dead learner is started again from its last
    checkpoint (resume:=true), each once the network `links` the run started on carry again
    (supervisor/network.py: a node started while one is down would never use it). Returns
    (reason, dead child)."""
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps or None, unit='step', dynamic_ncols=True, file=sys.stderr)
    last_print, rate = 0.0, WindowRate()
    try:
        while True:
            time.sleep(POLL_SECONDS)
            monitor.take_pending()
            for child in children:
                if child.alive():
                    continue
                # Refused parameters, a full disk: starting it again cannot help.
                if child.restarts >= respawn or child.proc.returncode in NO_RESTART \
                        or (monitor.status and monitor.status.done):
                    return 'died', child
                down = sorted(links_down(links)) if links else []
                if down:
                    if not child.held:
                        print(f'[bringup] {child.name} died with code {child.proc.returncode}; '
                              f'its restart waits for {", ".join(down)} to carry again (a node '
                              'started while a link is down would never use it)',
                              file=sys.stderr, flush=True)
                        child.held = True
                    continue
                child.held = False
                print(f'[bringup] {child.name} died with code {child.proc.returncode}; '
                      f'restart {child.restarts + 1} of {respawn}. Last lines of '
                      f'{child.log_path}:\n{child.tail(8)}', file=sys.stderr, flush=True)
                # The learner from its checkpoint, a policy with its decayed schedule.
                child.restart(['-p', 'resume:=true'] if child.name.startswith(('learner',
                                                                               'policy')) else ())
                monitor.restarts += 1
            if stop['signal'] is not None:
                return f'stopped by {signal.Signals(stop["signal"]).name}', None
            s = monitor.status
            if s is None:
                continue
            post = {'episodes': monitor.episodes, 'updates': s.updates,
                    'upd/s': f'{rate.add(time.monotonic(), s.updates):.1f}'}
            if monitor.last_eval is not None:
                post['eval_return'] = f'{monitor.last_eval.mean_return:.2f}'
                if not math.isnan(monitor.last_eval.success_rate):
                    post['eval_success'] = f'{monitor.last_eval.success_rate:.2f}'
            if bar is not None:
                bar.n = s.trained_steps
                bar.set_postfix(post, refresh=True)
            elif time.monotonic() - last_print > 10:
                last_print = time.monotonic()
                print(f'[bringup] steps {s.trained_steps}/{steps} ' + ' '.join(
                    f'{k}={v}' for k, v in post.items()), flush=True)
            if s.done:
                return 'done', None
    finally:
        if bar is not None:
            bar.close()
