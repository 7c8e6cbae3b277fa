"""Saving and loading a full replay buffer (what a resume costs), in seconds.

    python -m dexr_ros.benchmarks.replay_io [--task Humanoid] [--transitions 1000000]

Fills a buffer with random transitions of the task's sizes, saves it as the learner and the
runner do (RunDirectory.save_arrays: one uncompressed .npz, replaced atomically), loads it back
(load_arrays) and refills a buffer from it. Numbers, not asserts.
"""
import argparse
import tempfile
import time

import numpy as np

from ..core.replay import ReplayBuffer
from ..core.tasks import task_spaces
from ..records.host import cpu_description
from ..records.runio import RunDirectory, load_arrays


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.replay_io',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--task', default='Humanoid')
    p.add_argument('--transitions', type=int, default=1_000_000)
    p.add_argument('--out', '--dir', dest='dir', help='where to write (default: a temporary '
                   'folder)')
    args = p.parse_args(argv)
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    obs_dim, act_dim, _ = task_spaces(args.task)
    n = args.transitions
    buf = ReplayBuffer(obs_dim, act_dim, capacity=n)
    rng = np.random.default_rng(0)
    chunk = 100_000
    for start in range(0, n, chunk):           # fill the arrays directly: this times I/O
        m = min(chunk, n - start)
        buf.obs[start:start + m] = rng.standard_normal((m, obs_dim), np.float32)
        buf.next_obs[start:start + m] = buf.obs[start:start + m]
    buf.pop.size = n
    size = sum(a.nbytes for a in (buf.obs, buf.next_obs, buf.action, buf.reward,
                                  buf.not_done, buf.phase))
    with tempfile.TemporaryDirectory(dir=args.dir) as tmp:
        run = RunDirectory(tmp, {}, tensorboard=False)
        t0 = time.perf_counter()
        run.save_arrays('replay.npz', buf.state_dict())
        t1 = time.perf_counter()
        data = load_arrays(f'{tmp}/replay.npz')
        other = ReplayBuffer(obs_dim, act_dim, capacity=n)
        other.load_state_dict(data)
        t2 = time.perf_counter()
    same = np.array_equal(other.obs[-5:], buf.obs[-5:])
    print(f'{args.task}: {n} transitions (obs {obs_dim}, act {act_dim}), {size / 2**30:.2f} '
          f'GiB: save {t1 - t0:.1f} s, load + refill {t2 - t1:.1f} s, round trip exact: {same}')


if __name__ == '__main__':
    main()
