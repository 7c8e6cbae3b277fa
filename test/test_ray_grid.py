"""Grids on a real Ray cluster: two worker nodes of one CPU each on this machine (Ray's own
multi-node-on-one-host support), started in a temp dir and stopped at the end. A 4-job grid
gives the same per-run CSVs as on the local pool; with a worker node killed mid-job, Ray retries
the job, which continues from its checkpoint, and the grid completes with no duplicate rows."""
import csv
import json
import shutil
import tempfile
import threading
import time

import pytest
import yaml

from dexr_ros.grids import grid as experiments
from dexr_ros.grids.ray_grid import (RayGridError, check_root_writable, connect,
                                         local_ray_tmpdir)

pytestmark = pytest.mark.slow

MB = 1024 * 1024
GRID = {'seeds': [0, 1], 'budget': {'locomotion': 200}, 'start_steps': 100,
        'eval_every': 100, 'eval_episodes': 1, 'hidden': [8, 8],
        'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp'], 'beta': [1]}]}
TIMED = {'steps_per_second', 'wall_seconds'}      # the only columns a clock writes


@pytest.fixture(scope='module')
def cluster():
    from ray.cluster_utils import Cluster
    # A short temp path: Ray's sockets live under it (Unix socket paths are limited to 107).
    tmp = tempfile.mkdtemp(prefix='ray', dir='/tmp')
    with local_ray_tmpdir(tmp):
        c = Cluster(initialize_head=True, head_node_args={
            'num_cpus': 0, 'include_dashboard': False, 'object_store_memory': 80 * MB,
            '_system_config': {'health_check_period_ms': 1000,
                               'health_check_failure_threshold': 3},
            'temp_dir': tmp})
        workers = [c.add_node(num_cpus=1, object_store_memory=80 * MB) for _ in range(2)]
        c.wait_for_nodes()
        try:
            yield c, workers
        finally:
            c.shutdown()
            shutil.rmtree(tmp, ignore_errors=True)


def rows(path, drop=()):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_a_grid_on_ray_gives_the_local_grids_csvs(cluster, tmp_path, capfd):
    c, _ = cluster
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(GRID))
    local, ray_root = tmp_path / 'local', tmp_path / 'ray'
    t0 = time.monotonic()
    for job in experiments.pack_jobs(experiments.expand_grid(GRID)):
        experiments.run_job(job, local)          # what a local pool worker runs, here
    t1 = time.monotonic()
    _, failures = experiments.run_grid(path, ray_root, ray_address=c.address)
    t2 = time.monotonic()
    assert not failures
    out = capfd.readouterr().out
    with capfd.disabled():
        print(f'\nthe 4-job grid: {t1 - t0:.1f} s in this process, {t2 - t1:.1f} s on the Ray '
              'cluster (2 nodes of 1 CPU; its start-up not included)')
    assert '4 to run as 4 job(s) on Ray cluster' in out
    assert 'Hopper td3 s0: return' in out and '4/4' in out
    specs = experiments.expand_grid(GRID)
    assert len(specs) == 4
    for spec in specs:
        a, b = spec.directory(local), spec.directory(ray_root)
        for name in ('episodes.csv', 'evaluations.csv'):      # (train.csv: every 1000 steps)
            assert rows(a / name, TIMED) == rows(b / name, TIMED), (spec, name)
            assert rows(b / name)                            # not two empty files
    # Done is done: the same command again runs nothing.
    experiments.run_grid(path, ray_root, ray_address=c.address)
    assert '0 to run as 0 job(s)' in capfd.readouterr().out


def test_a_root_a_node_cannot_write_is_refused_in_one_line(cluster, tmp_path):
    c, _ = cluster
    ray = connect(c.address)
    try:
        read_only = tmp_path / 'ro'
        read_only.mkdir(mode=0o500)
        with pytest.raises(RayGridError, match='not writable on every Ray node'):
            check_root_writable(ray, read_only / 'grid')
    finally:
        ray.shutdown()


# Its own bounds (240 s to the checkpoints, 480 s to the end) over the suite's 300 s: with one
# node left the retried job waits for the other, and a loaded 2-core host took over 300 s.
@pytest.mark.timeout(780)
def test_a_job_whose_node_dies_is_retried_and_continues_from_its_checkpoint(cluster, tmp_path):
    c, workers = cluster
    # 1500 steps with a checkpoint every 150: a job needs seconds after its first checkpoint,
    # time enough to kill its node under it (at 600 steps one job had finished before both
    # had a checkpoint, and the kill hit nothing).
    grid = dict(GRID, budget={'locomotion': 1500}, eval_every=150,
                cells=[{'tasks': ['Hopper'], 'algorithms': ['td3'], 'beta': [1]}])
    path, root = tmp_path / 'g.yaml', tmp_path / 'ray'
    path.write_text(yaml.safe_dump(grid))
    result = {}
    driver = threading.Thread(target=lambda: result.update(zip(
        ('root', 'failures'), experiments.run_grid(path, root, ray_address=c.address))))
    driver.start()
    try:
        # The first checkpoint: kill both worker nodes, so that whichever node holds the
        # checkpointed job dies under it; two fresh nodes take the retries.
        deadline = time.monotonic() + 240
        while not list(root.rglob('checkpoint.pt')):
            assert time.monotonic() < deadline and driver.is_alive(), 'no checkpoint'
            time.sleep(0.05)
        for node in workers:
            c.remove_node(node, allow_graceful=False)
        workers[:] = [c.add_node(num_cpus=1, object_store_memory=80 * MB) for _ in range(2)]
        driver.join(timeout=480)
        assert not driver.is_alive(), 'the grid did not finish after its nodes died'
    finally:
        while len(workers) < 2:                       # the fixture's two again
            workers.append(c.add_node(num_cpus=1, object_store_memory=80 * MB))
    assert result['failures'] == []
    resumed = []
    for spec in experiments.expand_grid(grid):
        out = spec.directory(root)
        assert (out / 'summary.json').is_file()
        resumed.append(json.loads((out / 'summary.json').read_text()).get('resumed_at_step'))
        evals = [int(r['env_steps']) for r in rows(out / 'evaluations.csv')]
        assert evals == list(range(150, 1501, 150))
        episodes = [int(r['episode']) for r in rows(out / 'episodes.csv')]
        assert episodes == list(range(1, len(episodes) + 1)) and len(episodes) > 5   # none twice
        assert json.loads((out / 'summary.json').read_text())['env_steps'] == 1500
    # The killed node's job was retried from its checkpoint, not trained again from step 0
    # (a failed resume deletes the run and restarts it: every assertion above would hold).
    assert any(at is not None and 0 < at < 1500 for at in resumed), resumed


def test_without_ray_the_grid_never_imports_it(tmp_path):
    import subprocess
    import sys
    code = ('import sys; from dexr_ros.grids import grid; '
            "grid.main(['status', sys.argv[1], '--out', sys.argv[2]]); "
            "print('ray' in sys.modules)")
    path = tmp_path / 'g.yaml'
    path.write_text(yaml.safe_dump(GRID))
    out = subprocess.run([sys.executable, '-c', code, str(path), str(tmp_path / 'r')],
                         capture_output=True, text=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == 'False', out.stdout + out.stderr
