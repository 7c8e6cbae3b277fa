"""Training speed against a peer: stable-baselines3 TD3, our td3 and our dexr (each intrinsic
model), env steps per second with one update per step, on the same task and sizes; and the
achieved GFLOP/s of our update against a plain matmul of the same shapes (the practical limit).

    python -m dexr_ros.benchmarks.peers [--task Hopper] [--steps 2000] [--threads 2] \
        [--impl reference fast compiled] [--precision fp32 bf16] [--one-output sum baddbmm] \
        [--rounds 3]

stable-baselines3 is an optional benchmark dependency: pip install -r tools/requirements-bench.txt
Numbers, not asserts.
"""
import argparse
import tempfile
import time

import numpy as np
import torch

from ..core.algorithms import make_learner
from ..core.config import PRECISIONS, AgentConfig, IntrinsicConfig, RunConfig
from ..core.stacked import ONE_OUTPUT_MODES, bf16_matmul_mode, one_output as one_output_mode
from ..core.tasks import make_task
from ..runners.population import Trainer
from ..records.host import cpu_description
from .learner import filled_buffer, interleaved

IMPLS = ('reference', 'fast', 'compiled')
WARMUP = 1000  # random-action steps before learning, for every contender


def sb3_steps_per_second(task, steps, seed=0):
    try:
        from stable_baselines3 import TD3
        from stable_baselines3.common.callbacks import BaseCallback
    except ImportError:
        return None
    marks = {}

    class Clock(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == WARMUP + 1:
                marks['start'] = time.perf_counter()
            return True

    env = make_task(task)
    model = TD3('MlpPolicy', env, learning_starts=WARMUP, batch_size=256, train_freq=1,
                gradient_steps=1, policy_kwargs={'net_arch': [256, 256]}, device='cpu',
                seed=seed, verbose=0)
    model.learn(total_timesteps=WARMUP + steps, callback=Clock())
    return (steps - 1) / (time.perf_counter() - marks['start'])


def ours_steps_per_second(task, steps, algorithm, model='disagreement', impl='fast', seed=0,
                          precision='fp32', one_output='sum'):
    cfg = RunConfig(task=task, steps=WARMUP + steps, seed=seed, start_steps=WARMUP,
                    eval_every=0, eval_episodes=0, log_every=10 ** 9,
                    agent=AgentConfig(algorithm=algorithm, impl=impl,
                                      intrinsic=IntrinsicConfig(model=model)))
    with one_output_mode(one_output), tempfile.TemporaryDirectory() as tmp:
        summary = Trainer(cfg, tmp, progress=False, tensorboard=False,
                          precision=precision).train()
    return summary['training_steps_per_second']


def achieved_gflops(task, algorithm, model, impl, seconds=3.0):
    """GFLOP/s of learner updates alone (FLOPs counted by torch's FlopCounterMode)."""
    from torch.utils.flop_counter import FlopCounterMode
    env = make_task(task)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    learner = make_learner(obs_dim, act_dim, env.action_space.high.astype(np.float32),
                           AgentConfig(algorithm=algorithm, impl=impl,
                                       intrinsic=IntrinsicConfig(model=model)))
    buf = filled_buffer(env, 5000)
    for _ in range(10):
        learner.update(buf.sample(256))
    counter = FlopCounterMode(display=False)
    with counter:
        for _ in range(2):  # two updates: one with and one without the delayed actor step
            learner.update(buf.sample(256))
    flops_per_update = counter.get_total_flops() / 2
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        learner.update(buf.sample(256))
        n += 1
    per_second = n / (time.perf_counter() - start)
    return flops_per_update / 1e9, flops_per_update * per_second / 1e9


def matmul_limit(seconds=2.0):
    """GFLOP/s of the update's dominant shape, (256 x 256) @ (256 x 256): mm and 4-stack bmm."""
    out = {}
    for name, a, b in (('mm', torch.randn(256, 256), torch.randn(256, 256)),
                       ('bmm x4', torch.randn(4, 256, 256), torch.randn(4, 256, 256))):
        op = torch.mm if a.dim() == 2 else torch.bmm
        for _ in range(20):
            op(a, b)
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            op(a, b)
            n += 1
        flops = 2 * a.numel() * b.shape[-1]
        out[name] = flops * n / (time.perf_counter() - start) / 1e9
    return out


def variants(impls, precisions, one_outputs):
    """(impl, precision, one-output mode) to measure: the reference learner is fp32 with the
    multiply and sum only, and a one-output mode is an fp32 choice."""
    return [(impl, prec, one_output) for impl in impls for prec in precisions
            for one_output in one_outputs
            if (impl != 'reference' or (prec, one_output) == ('fp32', 'sum'))
            and (prec == 'fp32' or one_output == 'sum')]


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.peers',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--task', default='Hopper')
    p.add_argument('--steps', type=int, default=2000, help='timed training steps per contender')
    p.add_argument('--threads', type=int, default=2)
    # The flags the learner and population benchmarks share (issue 40): --impl, --precision,
    # --one-output, each a list measured side by side.
    p.add_argument('--impl', nargs='+', default=['reference', 'fast'], choices=IMPLS,
                   help='the learners to measure (reference: fp32 only; compiled: the '
                        'gradients compiled with their backward passes, compilation left out '
                        'of the timing)')
    p.add_argument('--precision', '--precisions', dest='precisions', nargs='+', default=['fp32'],
                   choices=PRECISIONS,
                   help='each impl once per matmul precision (bf16: bf16 copies of fp32 '
                        'masters, docs/performance.md)')
    p.add_argument('--one-output', nargs='+', default=['sum'], choices=ONE_OUTPUT_MODES,
                   help="fp32 one-output layers (the critics' last) as a multiply and sum (now) "
                        'or a baddbmm (before); both: side by side')
    # The flags these were before (docs/performance.md's earlier commands), kept working.
    p.add_argument('--skip-reference', action='store_true', help=argparse.SUPPRESS)
    p.add_argument('--compiled', action='store_true', help=argparse.SUPPRESS)
    p.add_argument('--one-output-baddbmm', action='store_true', help=argparse.SUPPRESS)
    p.add_argument('--rounds', type=int, default=1,
                   help='train every contender this many times, interleaved (every other '
                        'round in reverse order, so no contender always runs first or last), '
                        'and report the median')
    args = p.parse_args(argv)
    args.impl = [i for i in dict.fromkeys(args.impl + ['compiled'] * args.compiled)
                 if not (args.skip_reference and i == 'reference')]
    args.one_output = list(dict.fromkeys(args.one_output + ['baddbmm'] * args.one_output_baddbmm))
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    if 'bf16' in args.precisions:
        print(f'bf16 matmuls: {bf16_matmul_mode()}')
    torch.set_num_threads(args.threads)
    print(f'task {args.task}, (256, 256) nets, batch 256, 1 update per env step, '
          f'{args.steps} timed steps after {WARMUP} random ones, {args.threads} threads')
    contenders = {'stable-baselines3 TD3': lambda: sb3_steps_per_second(args.task, args.steps)}
    impls = args.impl
    for impl, prec, one_output in variants(impls, args.precisions, args.one_output):
        label = impl if prec == 'fp32' else f'{impl} {prec}'
        label += ' (1-out baddbmm)' if one_output == 'baddbmm' else ''
        for algorithm, model in (('td3', 'disagreement'), ('dexr', 'disagreement'),
                                 ('dexr', 'icm'), ('dexr', 'dynamics')):
            name = f'{label} {algorithm}' + (f'+{model}' if algorithm == 'dexr' else '')
            contenders[name] = (lambda a=algorithm, m=model, i=impl, pr=prec, o=one_output:
                                ours_steps_per_second(args.task, args.steps, a, m, i,
                                                      precision=pr, one_output=o))
    runs = interleaved(lambda name: contenders[name](), contenders, args.rounds)
    if runs['stable-baselines3 TD3'][0] is None:
        print('stable-baselines3 not installed: pip install -r tools/requirements-bench.txt')
        del runs['stable-baselines3 TD3']
    median = {name: float(np.median(v)) for name, v in runs.items()}
    sb3 = median.get('stable-baselines3 TD3')
    label = 'env steps/s' if args.rounds == 1 else f'median of {args.rounds}'
    print(f'{"trainer":<42}{label:>14}{"vs SB3":>9}' + ('  rounds' if args.rounds > 1 else ''))
    for name, sps in median.items():
        ratio = f'{sps / sb3:8.2f}x' if sb3 else '      -'
        each = '  ' + ' '.join(f'{x:.1f}' for x in runs[name]) if args.rounds > 1 else ''
        print(f'{name:<42}{sps:>14.1f}{ratio}{each}')
    limit = matmul_limit()
    print('matmul limit: ' + ', '.join(f'{k} {v:.0f} GFLOP/s' for k, v in limit.items()))
    for impl in [i for i in impls if i != 'compiled']:    # FLOPs counted on the eager update
        for algorithm, model in (('td3', 'disagreement'), ('dexr', 'disagreement')):
            gf, rate = achieved_gflops(args.task, algorithm, model, impl)
            name = f'{impl} {algorithm}' + ('+' + model if algorithm == 'dexr' else '')
            print(f'{name:<30} {gf:.2f} GFLOP/update, {rate:6.0f} GFLOP/s = '
                  f'{rate / limit["mm"]:.0%} of mm, {rate / limit["bmm x4"]:.0%} of bmm x4')


if __name__ == '__main__':
    main()
