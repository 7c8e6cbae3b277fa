"""What a grid pays for Ray on one machine: a cluster's start-up, and a tiny 4-run grid on the
local pool against the same grid on a Ray cluster of as many 1-CPU nodes.

    python -m dexr_ros.grids.ray_timing [--nodes 2] [--steps 200]

Numbers, not asserts; the host's CPU first (numbers compare within one host).
"""
import argparse
import shutil
import tempfile
import time
from pathlib import Path

import yaml

from ..records.host import cpu_description
from . import grid as experiments
from .ray_grid import local_ray_tmpdir

MB = 1024 * 1024


def tiny_grid(steps):
    return {'seeds': [0, 1], 'budget': {'locomotion': steps}, 'start_steps': 100,
            'eval_every': steps // 2, 'eval_episodes': 1, 'hidden': [8, 8],
            'cells': [{'tasks': ['Hopper'], 'algorithms': ['td3', 'exp'], 'beta': [1]}]}


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.grids.ray_timing',
                                description='What a grid pays for Ray on one machine '
                                            '(prints numbers).')
    p.add_argument('--nodes', type=int, default=2, help='1-CPU worker nodes (and pool workers)')
    p.add_argument('--steps', type=int, default=200, help='budget of each of the 4 runs')
    args = p.parse_args(argv)
    from ray.cluster_utils import Cluster
    print(f'host: {cpu_description()}', flush=True)
    tmp = Path(tempfile.mkdtemp(prefix='raybench', dir='/tmp'))
    try:
        path = tmp / 'grid.yaml'
        path.write_text(yaml.safe_dump(tiny_grid(args.steps)))
        t0 = time.monotonic()
        experiments.run_grid(path, tmp / 'local', workers=args.nodes)
        local = time.monotonic() - t0
        with local_ray_tmpdir(tmp):
            t0 = time.monotonic()
            cluster = Cluster(initialize_head=True, head_node_args={
                'num_cpus': 0, 'include_dashboard': False, 'object_store_memory': 80 * MB,
                'temp_dir': str(tmp / 'ray')})
            for _ in range(args.nodes):
                cluster.add_node(num_cpus=1, object_store_memory=80 * MB)
            cluster.wait_for_nodes()
            start = time.monotonic() - t0
            try:
                t0 = time.monotonic()
                experiments.run_grid(path, tmp / 'ray-grid', ray_address=cluster.address)
                on_ray = time.monotonic() - t0
            finally:
                t0 = time.monotonic()
                cluster.shutdown()
                stop = time.monotonic() - t0
        print(f'4 runs of {args.steps} steps (Hopper td3/exp, (8, 8)): local pool of '
              f'{args.nodes} workers {local:.1f} s; Ray cluster of {args.nodes} 1-CPU nodes: '
              f'start-up {start:.1f} s, the grid {on_ray:.1f} s, shutdown {stop:.1f} s '
              f'(Ray / local: {on_ray / local:.1f}x)')
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == '__main__':
    main()
