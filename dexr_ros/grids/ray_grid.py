"""A grid's jobs as Ray tasks on a cluster the user started (experiments run GRID --ray ADDRESS).

Ray is imported here only, and only with --ray. Each population job is one task asking for the
CPUs its runs use (1: a grid's in-process runs train on one torch thread; 2 for a run through
the ROS graph, whose three node processes share them). A task whose worker or node dies is
retried by Ray (RETRIES times) and continues from its members' checkpoints: the same resume an
interrupted local grid uses, so a retried job redoes at most what came after its last
checkpoint. Run directories go under the grid root, which every node must see at the same path
(a shared filesystem: NFS, a cloud file share); the driver checks that each node can write it
before any job starts. Jobs' progress lines reach the driver's log through Ray's log forwarding.
python -m dexr_ros.grids.ray_timing times what that costs on one machine.
"""
import contextlib
import os
import uuid
from pathlib import Path

RETRIES = 3
CANCEL_WAIT_S = 120


class RayGridError(ValueError):
    pass


@contextlib.contextmanager
def local_ray_tmpdir(tmp):
    """Around a cluster started in this process (ray.cluster_utils.Cluster: the tests, the
    timing): Ray writes the cluster's address to $RAY_TMPDIR/ray/ray_current_cluster whatever
    temp_dir says, and never makes that folder (`ray start` does), so on a fresh machine
    without /tmp/ray the cluster failed to start. Points RAY_TMPDIR into `tmp` meanwhile."""
    old = os.environ.get('RAY_TMPDIR')
    os.environ['RAY_TMPDIR'] = str(tmp)
    os.makedirs(os.path.join(tmp, 'ray'), exist_ok=True)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop('RAY_TMPDIR', None)
        else:
            os.environ['RAY_TMPDIR'] = old


def job_resources(job):
    return {'num_cpus': 2 if job[0].via_ros else 1}


def connect(address):
    import ray
    try:
        ray.init(address=address, log_to_driver=True, logging_level='warning',
                 configure_logging=True)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise RayGridError(f'cannot connect to the Ray cluster at {address!r}: {e}') from None
    return ray


def _write_probe(root):
    """On one node: write and remove a file under the grid root; '' or what failed."""
    import socket
    path = Path(root) / f'.ray-write-check-{uuid.uuid4().hex[:8]}'
    try:
        path.write_text(socket.gethostname())
        path.unlink()
        return ''
    except OSError as e:
        return f'{socket.gethostname()}: {e}'


def check_root_writable(ray, root):
    """Refuse (RayGridError, one line) a root that a node with CPUs cannot write."""
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy
    probe = ray.remote(num_cpus=0)(_write_probe)
    nodes = [n for n in ray.nodes() if n.get('Alive') and n['Resources'].get('CPU', 0) > 0]
    if not nodes:
        raise RayGridError('the Ray cluster has no node with CPUs to run jobs on')
    answers = ray.get([probe.options(scheduling_strategy=NodeAffinitySchedulingStrategy(
        n['NodeID'], soft=False)).remote(str(root)) for n in nodes])
    failed = [a for a in answers if a]
    if failed:
        raise RayGridError(f'grid root {root} is not writable on every Ray node '
                           f'({"; ".join(failed)}): put it on a filesystem that every node '
                           'mounts at the same path')


def run_jobs(run_job, jobs, root, extend_from, address, report, stop_mark):
    """run_job(job, root, extend_from) of every job as a task on the cluster at `address`;
    report(job, results, error) as each ends. On Ctrl-C: `stop_mark` is written (queued jobs
    refuse to start), the running tasks are cancelled and given time to checkpoint."""
    ray = connect(address)
    try:
        # The nodes' working directories are not the driver's: every path absolute.
        root = Path(os.path.abspath(root))
        extend_from = [os.path.abspath(r) for r in extend_from] if extend_from else extend_from
        check_root_writable(ray, root)
        remote = ray.remote(max_retries=RETRIES, retry_exceptions=False)(run_job)
        refs = {remote.options(**job_resources(job)).remote(job, str(root), extend_from): job
                for job in jobs}
        try:
            while refs:
                ready, _ = ray.wait(list(refs), num_returns=1)
                for ref in ready:
                    job = refs.pop(ref)
                    try:
                        results = ray.get(ref)
                    except Exception as e:  # noqa: BLE001 - a failed job; the rest go on
                        report(job, None, e)
                    else:
                        report(job, results, None)
        except KeyboardInterrupt:
            # A KeyboardInterrupt in each running task: its trainer checkpoints, as a local
            # worker does on Ctrl-C; queued tasks are dropped. Waited for, so that shutting
            # the driver down does not kill a task before its checkpoint is written.
            Path(stop_mark).touch()
            for ref in refs:
                ray.cancel(ref, force=False)
            ray.wait(list(refs), num_returns=len(refs), timeout=CANCEL_WAIT_S)
            raise
    finally:
        ray.shutdown()
