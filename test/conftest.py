"""Shared pytest set-up: ROS isolation for every test run, and the rclpy fixtures.

Each test gets its own ROS_DOMAIN_ID and localhost-only discovery, so tests never see another
run's nodes (nor a user's), and a private rclpy Context that is shut down after it.
"""
import os
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

# Localhost-only discovery (ROS 2 Jazzy's knob); set before any rclpy context exists and
# inherited by every node process a test starts.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ.setdefault('RCUTILS_LOGGING_BUFFERED_STREAM', '0')
# torch.compile's caches in the user's cache directory, not /tmp (often emptied at boot): a
# second run of the suite reuses the compiled graphs (~1 min each cold on a 2-core host). The
# caches key each graph by its code, shapes and torch version, so a change recompiles.
os.environ.setdefault('TORCHINDUCTOR_CACHE_DIR', str(Path(os.environ.get(
    'XDG_CACHE_HOME', Path.home() / '.cache')) / 'dexr_ros' / 'torchinductor'))

@pytest.fixture
def ros_domain_id(monkeypatch):
    """Give this test its own ROS domain, claimed host-wide (nodes/domains.py: no other suite,
    benchmark or grid on this machine holds it meanwhile); child processes inherit it through
    the environment."""
    from dexr_ros.nodes.domains import claim_domain
    with claim_domain() as claim:
        monkeypatch.setenv('ROS_DOMAIN_ID', str(claim.domain_id))
        yield claim.domain_id


@pytest.fixture
def ros_context(ros_domain_id):
    """A private, initialised rclpy Context on the test's own domain, shut down afterwards."""
    import rclpy  # a missing rclpy is a broken set-up: let the ImportError fail the test
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def executor(ros_context):
    """A single-threaded executor on the test's private context."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        ex.shutdown()


@pytest.fixture
def spin_until(executor):
    """Spin `executor` until `predicate()` is true, failing the test (never hanging) on timeout."""

    def _spin_until(predicate, timeout=20.0, what='condition'):
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                pytest.fail(f'timed out after {timeout:.0f} s waiting for {what}')
            executor.spin_once(timeout_sec=0.05)

    return _spin_until


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """One intra-op thread: deterministic, and no oversubscription on a loaded 2-core machine."""
    try:
        import torch
    except ImportError:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


@pytest.fixture
def tmpfs(tmp_path):
    """tmpfs(size) -> a fresh tmpfs of that size ('600k', '16m') as a disk that can fill up;
    unmounted after the test. Mounting needs root: skipped (and said) elsewhere."""
    import subprocess
    mounts = []

    def mount(size):
        mnt = tmp_path / f'disk{len(mounts)}'
        mnt.mkdir()
        if subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size}', 'tmpfs', str(mnt)],
                          capture_output=True).returncode != 0:
            pytest.skip('mounting a tmpfs needs root')
        mounts.append(mnt)
        return mnt
    yield mount
    for mnt in mounts:
        subprocess.run(['umount', str(mnt)], capture_output=True)
