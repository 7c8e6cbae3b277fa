"""Learner updates per second (td3 vs dexr with each intrinsic model) and raw collection speed.

    python -m dexr_ros.benchmarks.learner [--task Hopper] [--seconds 10] [--threads 2]
        [--impl fast] [--one-output sum baddbmm] [--rounds 3] [--precision fp32 bf16]
        [--bf16-matmuls native fp32]
        [--cpu-time --threads 1]
    python -m dexr_ros.benchmarks.learner --profile [--precision fp32 bf16]

One update = what the learner does per env step: td3 one TD3 update; dexr two TD3 updates, the
intrinsic reward of the batch and one intrinsic-model update. Numbers, not asserts.
"""
import argparse
import time

import numpy as np
import torch

from ..core.algorithms import make_learner
from ..core.config import IMPLS, AgentConfig, IntrinsicConfig
from ..core.replay import ReplayBuffer
from ..core.stacked import (BF16_MATMUL_MODES, ONE_OUTPUT_MODES, StackedLinear,
                            bf16_matmul_mode, bf16_matmuls, one_output)
from ..core.tasks import make_task
from ..records.host import cpu_description


def filled_buffer(env, n, seed=0):
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    buf = ReplayBuffer(obs_dim, act_dim, capacity=n, seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        buf.add(rng.standard_normal(obs_dim), rng.uniform(-1, 1, act_dim), rng.random(),
                rng.standard_normal(obs_dim), rng.random() < 0.01, rng.integers(0, 2))
    return buf


def updates_per_second(learner, buf, seconds, batch_size, clock=time.perf_counter):
    """clock: wall time (perf_counter), or this process's CPU time (process_time): at one
    thread the latter holds within ~5% from round to round on a shared VM whose wall-clock
    rate of the same learner moved 30-60% (issue 31)."""
    for _ in range(10):  # warm-up: allocator, first-touch, Adam state
        learner.update(buf.sample(batch_size))
    n, start = 0, clock()
    while clock() - start < seconds:
        for _ in range(10):
            learner.update(buf.sample(batch_size))
        n += 10
    return n / (clock() - start)


def interleaved(measure, names, rounds):
    """{name: [measure(name) per round]}, every other round in reverse order: this VM's speed
    drifts by a third within minutes, so no contender may always run first or last."""
    names = list(names)
    runs = {name: [] for name in names}
    for r in range(rounds):
        for name in names if r % 2 == 0 else reversed(names):
            runs[name].append(measure(name))
    return runs


def collection_steps_per_second(env, seconds, seed=0):
    env.reset(seed=seed)
    env.action_space.seed(seed)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, term, trunc, _ = env.step(env.action_space.sample())
        n += 1
        if term or trunc:
            env.reset()
    return n / (time.perf_counter() - start)


MATMULS = ('aten::bmm', 'aten::baddbmm', 'aten::mm', 'aten::addmm')


def profile_update(learner, buf, updates=60, batch_size=256, top=10):
    """Where one update's time goes (torch.profiler, CPU): wall ms per update, the matmuls'
    own time, everything else, and the ops that take the most of it."""
    from torch.profiler import ProfilerActivity, profile
    for _ in range(10):
        learner.update(buf.sample(batch_size))
    batches = [buf.sample(batch_size) for _ in range(updates)]
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        start = time.perf_counter()
        for b in batches:
            learner.update(b)
        wall = (time.perf_counter() - start) * 1000 / updates
    events = prof.key_averages()
    own = {e.key: e.self_cpu_time_total / 1000 / updates for e in events}   # ms per update
    matmul = sum(own.get(k, 0.0) for k in MATMULS)
    rest = sorted(((v, k) for k, v in own.items() if k not in MATMULS), reverse=True)[:top]
    return {'wall': wall, 'matmul': matmul, 'other': wall - matmul, 'top': rest}


def print_profiles(learners, buf, rounds=1, updates=60):
    """One profile of each learner per round, interleaved; medians (with each round's
    "other") when rounds > 1."""
    print(f'{"learner":<34}{"ms/update":>10}{"matmul":>9}{"other":>9}  (torch.profiler, '
          'self CPU time; the profiler adds its own overhead to "other"'
          + (f'; medians of {rounds} interleaved rounds' if rounds > 1 else '') + ')')
    runs = interleaved(lambda name: profile_update(learners[name], buf, updates),
                       learners, rounds)
    for name, rs in runs.items():
        wall, matmul, other = (float(np.median([r[key] for r in rs]))
                               for key in ('wall', 'matmul', 'other'))
        each = ('  other: ' + ', '.join(f'{r["other"]:.2f}' for r in rs) if rounds > 1 else '')
        print(f'{name:<34}{wall:>10.2f}{matmul:>9.2f}{other:>9.2f}'
              f'  ({100 * matmul / wall:.0f}% matmul){each}')
    for name, rs in runs.items():
        print(f'{name}: the most time outside matmuls, ms per update (last round)')
        for ms, op in rs[-1]['top']:
            print(f'    {ms:7.3f}  {op}')


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.learner',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--task', default='Hopper')
    p.add_argument('--seconds', type=float, default=10.0, help='per measurement')
    p.add_argument('--threads', type=int, default=2)
    p.add_argument('--impl', nargs='+', default=['reference', 'fast'],
                   choices=IMPLS)
    p.add_argument('--one-output', nargs='+', default=['sum'], choices=ONE_OUTPUT_MODES,
                   help="fp32 one-output layers (the critics' last) as a multiply and sum "
                        '(now) or a baddbmm (before); both: side by side')
    p.add_argument('--bf16-matmuls', nargs='+', default=None, choices=BF16_MATMUL_MODES,
                   help="bf16 layers with torch's bf16 kernels (native) or as fp32 products of "
                        'the bf16 operands, rounded to bf16 (fp32); default: what this host '
                        'uses (native with AMX or AVX-512 BF16); both: side by side')
    p.add_argument('--rounds', type=int, default=1,
                   help='measure (or profile) every learner this many times, interleaved (every '
                        'other round in reverse order), and report the median')
    p.add_argument('--profile', action='store_true',
                   help='where the time of one td3 and dexr+disagreement update goes: '
                        'matmuls against everything else (torch.profiler), per precision and '
                        'impl (fast and compiled; reference left out)')
    p.add_argument('--precision', '--precisions', dest='precisions', nargs='+', default=None, choices=['fp32', 'bf16'],
                   help='the precisions to measure (default: fp32; with --profile both); bf16 '
                        'runs on impl fast and compiled')
    p.add_argument('--cpu-time', action='store_true',
                   help="rate per second of this process's CPU time, not of wall time: with "
                        '--threads 1, a before/after that holds on a loaded or noisy host')
    args = p.parse_args(argv)
    if args.cpu_time and args.threads != 1:
        p.error('--cpu-time needs --threads 1 (CPU time adds up every thread, idle spinning '
                'ones too)')
    if args.precisions is None:
        args.precisions = ['fp32', 'bf16'] if args.profile else ['fp32']
    if args.bf16_matmuls is None:
        args.bf16_matmuls = ['fp32' if StackedLinear.bf16_via_fp32 else 'native']
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    if 'bf16' in args.precisions:
        print(f'bf16 matmuls: {" and ".join(args.bf16_matmuls)} (this host: '
              f'{bf16_matmul_mode()})')
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    env = make_task(args.task)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    high = env.action_space.high.astype(np.float32)
    buf = filled_buffer(env, 20_000)
    if args.profile:
        print(f'task {args.task}, nets (256, 256), batch 256, torch {torch.__version__}, '
              f'{args.threads} threads')
        impls = [i for i in args.impl if i != 'reference'] or ['fast']
        with bf16_matmuls(args.bf16_matmuls[0]):
            print_profiles({f'{impl} {alg} {prec}': make_learner(
                obs_dim, act_dim, high, AgentConfig(algorithm=alg, impl=impl), precision=prec)
                for impl in impls for prec in args.precisions for alg in ('td3', 'dexr')}, buf,
                args.rounds)
        return
    clock = time.process_time if args.cpu_time else time.perf_counter
    print(f'task {args.task} (obs {obs_dim}, act {act_dim}), nets (256, 256), batch 256, '
          f'torch {torch.__version__}, {args.threads} threads, {args.seconds:.0f} s of '
          f'{"CPU" if args.cpu_time else "wall"} time each')
    rows = [('td3', None)] + [('dexr', m) for m in ('disagreement', 'icm', 'dynamics')]
    learners = {}
    for prec in args.precisions:
        for impl in args.impl if prec == 'fp32' else [i for i in args.impl
                                                        if i != 'reference']:
            # The one-output modes are fp32 layers', the bf16 matmul modes bf16 layers'.
            modes = (args.bf16_matmuls if prec == 'bf16' else
                     args.one_output if impl != 'reference' else args.one_output[:1])
            for mode in modes:
                for algorithm, model in rows:
                    cfg = AgentConfig(algorithm=algorithm, impl=impl,
                                      intrinsic=IntrinsicConfig(model=model or 'disagreement'))
                    learners[(impl, prec, mode, algorithm, model)] = make_learner(
                        obs_dim, act_dim, high, cfg, precision=prec)

    if not learners:
        p.error('nothing to measure: bf16 runs on --impl fast and compiled only')

    def measure(key):
        with one_output(key[2]) if key[1] == 'fp32' else bf16_matmuls(key[2]):
            return updates_per_second(learners[key], buf, args.seconds, 256, clock)

    rounds = interleaved(measure, learners, args.rounds)
    results = {key: float(np.median(v)) for key, v in rounds.items()}
    label = 'updates/s' if args.rounds == 1 else f'median of {args.rounds}'
    print(f'{"learner":<46}{label:>14}{"ms/update":>12}{"vs td3":>10}'
          + ('  rounds' if args.rounds > 1 else ''))
    for key, ups in results.items():
        impl, prec, mode, algorithm, model = key
        base = results[(impl, prec, mode, 'td3', None)]
        name = (f'{impl}' + (f' {prec}' if prec != 'fp32' else '')
                + (' (1-out baddbmm)' if mode == 'baddbmm' else '')
                + (f' (matmuls {"via fp32" if mode == "fp32" else mode})'
                   if prec == 'bf16' and len(args.bf16_matmuls) > 1 else '')
                + f' {algorithm}' + (f'+{model}' if model else ''))
        each = ('  ' + ' '.join(f'{x:.1f}' for x in rounds[key]) if args.rounds > 1 else '')
        print(f'{name:<46}{ups:>14.1f}{1000 / ups:>12.2f}{ups / base:>9.2f}x{each}')
    cps = collection_steps_per_second(env, args.seconds)
    print(f'collection, no learning (random actions): {cps:.0f} env steps/s')


if __name__ == '__main__':
    main()
