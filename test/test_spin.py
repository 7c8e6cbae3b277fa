"""nodes/spin.run_node's stop: a signal ends the spin between callbacks, and what close() sends
reaches its subscribers before the process goes."""
import signal
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.ros
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_stop_signal_lets_the_callback_finish_and_close_is_delivered(ros_context, executor,
                                                                        spin_until, sig):
    # rclpy's own handlers (the old run_node) raised KeyboardInterrupt inside the callback and
    # shut the context down first: close() could not publish, and the process exited 1 when
    # the interrupt landed in rclpy's C++ (a RuntimeError).
    from std_msgs.msg import String
    node = __import__('rclpy').create_node('listener', context=ros_context)
    executor.add_node(node)
    heard = []
    node.create_subscription(String, 'probe', lambda m: heard.append(m.data), 10)
    child = subprocess.Popen([sys.executable, str(HERE / 'stop_probe_node.py')], cwd=HERE,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        spin_until(lambda: 'busy' in heard or child.poll() is not None, 60.0, 'the callback')
        child.send_signal(sig)
        spin_until(lambda: child.poll() is not None and any(h.startswith('closed')
                                                            for h in heard), 30.0, 'the close')
        assert child.returncode == 0, child.stdout.read()
        assert heard[-1] == 'closed finished=True'
    finally:
        if child.poll() is None:
            child.kill()
        child.wait(timeout=10)
        node.destroy_node()
