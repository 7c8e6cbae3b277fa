"""Population training speed: aggregate env steps/s of K members in one process, fp32 and bf16,
against one fast single run (K sequential single runs have that run's aggregate rate).

    python -m dexr_ros.benchmarks.population [--task Hopper] [--members 1 4 8 16] [--steps 200]
        [--hidden 64 64] [--intrinsic-hidden 64 64] [--one-output sum baddbmm]
        [--impl fast compiled]

Every member trains with one update per env step; env stepping, acting, sampling and
evaluation-free training are all inside the timed loop. For each K it also times the pieces
on their own (update, sample, env steps + acting), to say what limits the rate. Numbers, not
asserts.
"""
import argparse
import tempfile
import time

import numpy as np
import torch

from ..core.config import AgentConfig, IntrinsicConfig, RunConfig, TD3Config
from ..core.stacked import ONE_OUTPUT_MODES, bf16_matmul_mode, one_output
from ..runners.population import CLOCK_AFTER_UPDATES, PopulationTrainer
from ..records.host import cpu_description

WARMUP = 500   # random-action steps before learning, per member


def _cfgs(task, k, steps, algorithm, model, hidden, intrinsic_hidden, impl='fast',
          batch_size=256):
    return [RunConfig(task=task, steps=WARMUP + steps, seed=s, start_steps=WARMUP,
                      eval_every=0, eval_episodes=0, log_every=10 ** 9,
                      agent=AgentConfig(algorithm=algorithm, beta=1.0, impl=impl,
                                        td3=TD3Config(hidden=hidden, batch_size=batch_size),
                                        intrinsic=IntrinsicConfig(model=model,
                                                                  hidden=intrinsic_hidden)))
            for s in range(k)]


def _rate(fn, seconds):
    fn()
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds or n < 3:
        fn()
        n += 1
    return n / (time.perf_counter() - start)


def measure(task, k, precision, steps, algorithm, model, hidden, device,
            intrinsic_hidden=(256, 256), impl='fast', batch_size=256):
    """(aggregate training env steps/s, pieces per second) of one population."""
    with tempfile.TemporaryDirectory() as tmp:
        trainer = PopulationTrainer(_cfgs(task, k, steps, algorithm, model, hidden,
                                          intrinsic_hidden, impl, batch_size),
                                    [f'{tmp}/m{i}' for i in range(k)], progress=False,
                                    tensorboard=False, precision=precision, device=device)
        summary = trainer.train()[0]
        lrn, buf = trainer.learner, trainer.buffer
        b = lrn.cfg.td3.batch_size
        obs = np.stack([env.reset(seed=i)[0] for i, env in enumerate(trainer.envs)])
        pieces = {
            'update': _rate(lambda: lrn.update(buf.sample(b, device)), 1.5),
            'sample': _rate(lambda: buf.sample(b, device), 0.5),
            # Acting at the run's last step (the schedule's end).
            'act': _rate(lambda: trainer.acting.step(obs, WARMUP + steps - 1), 0.5),
        }

        def env_steps():
            acts = np.zeros((k, trainer.envs[0].action_space.shape[0]), np.float32)
            for env, a in zip(trainer.envs, acts):
                _, _, term, trunc, _ = env.step(a)
                if term or trunc:
                    env.reset()
        pieces['env'] = _rate(env_steps, 0.5)
    return k * summary['training_steps_per_second'], pieces


def bmm_limit(k, dtype, seconds=1.0):
    a, b = torch.randn(k, 256, 256, dtype=dtype), torch.randn(k, 256, 256, dtype=dtype)
    return 2 * k * 256 ** 3 * _rate(lambda: torch.bmm(a, b), seconds) / 1e9


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.population',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--task', default='Hopper')
    p.add_argument('--algorithm', default='dexr')
    p.add_argument('--intrinsic', default='disagreement')
    p.add_argument('--members', type=int, nargs='+', default=[1, 4, 8, 16])
    p.add_argument('--precision', '--precisions', dest='precisions', nargs='+',
                   default=['fp32', 'bf16'])
    p.add_argument('--steps', type=int, default=200, help='timed training steps per member')
    p.add_argument('--hidden', type=int, nargs='+', default=[256, 256])
    p.add_argument('--intrinsic-hidden', type=int, nargs='+', default=[256, 256])
    p.add_argument('--batch-size', type=int, default=256, help="TD3's batch (A.4.1: 256)")
    p.add_argument('--threads', type=int, default=2)
    p.add_argument('--device', default='cpu')
    p.add_argument('--impl', nargs='+', default=['fast'], choices=['fast', 'compiled'],
                   help="the learner implementations, in this order (compiled: its "
                        "compilation, in the first updates, is left out of the rate)")
    p.add_argument('--one-output', nargs='+', default=['sum'], choices=ONE_OUTPUT_MODES,
                   help="fp32 one-output layers (the critics' last) as a multiply and sum "
                        '(now) or a baddbmm (before), in this order')
    args = p.parse_args(argv)
    if args.batch_size < 1:
        p.error('--batch-size must be at least 1')
    if args.steps <= CLOCK_AFTER_UPDATES:
        p.error(f'--steps must be above {CLOCK_AFTER_UPDATES}: the trainer times training '
                'from its first updates on')
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    if 'bf16' in args.precisions:
        print(f'bf16 matmuls: {bf16_matmul_mode()}')
    torch.set_num_threads(args.threads)
    hidden = tuple(args.hidden)
    where = args.device if args.device != 'cuda' else torch.cuda.get_device_name()
    print(f'task {args.task}, {args.algorithm}+{args.intrinsic}, {hidden} nets, intrinsic '
          f'{tuple(args.intrinsic_hidden)}, batch {args.batch_size}, '
          f'1 update per env step per member, {args.steps} timed steps after {WARMUP} random '
          f'ones, {args.threads} threads, device {where}', flush=True)
    base = None
    print(f'{"K":>3} {"prec":>5} {"agg steps/s":>12} {"vs 1 run":>9} | per second: '
          f'{"updates":>8} {"samples":>8} {"act":>8} {"env (all K)":>11}', flush=True)
    for impl in args.impl:
        for precision in args.precisions:
            for mode in args.one_output if precision == 'fp32' else ['sum']:
                for k in args.members:
                    with one_output(mode):
                        agg, pc = measure(args.task, k, precision, args.steps,
                                          args.algorithm, args.intrinsic, hidden, args.device,
                                          tuple(args.intrinsic_hidden), impl,
                                          args.batch_size)
                    if base is None:
                        base = agg       # the first row: one fast single run, or K as given
                    tag = (' (1-out baddbmm)' if mode == 'baddbmm' else '') + \
                        (f' ({impl})' if impl != 'fast' else '')
                    print(f'{k:>3} {precision:>5} {agg:>12.1f} {agg / base:>8.2f}x | '
                          f'{"":>11} {pc["update"]:>8.1f} {pc["sample"]:>8.0f} '
                          f'{pc["act"]:>8.0f} {pc["env"]:>11.0f}{tag}', flush=True)
    if args.device == 'cpu':
        print('matmul limit (256x256 @ 256x256): ' + ', '.join(
            f'bmm x{k} {name} {bmm_limit(k, dt):.0f} GFLOP/s'
            for k in (4, 16) for name, dt in (('fp32', torch.float32),
                                              ('bf16', torch.bfloat16))))


if __name__ == '__main__':
    main()
