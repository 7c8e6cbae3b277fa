"""In-process runner: one env, the core's learner, one gradient step per env step (no ROS).

    python -m dexr_ros.train --task PointMaze-MediumUMaze --algorithm dexr --steps 20000

It is also the baseline that the ROS graph's overhead is measured against.
"""
import argparse
import math
import sys
from pathlib import Path

import yaml

from ..core.config import ON_POLICY, PRECISIONS, replace
from ..core.options import add_replay_flags, add_run_flags, flags_given
from ..core.resolve import resolve_run, split_record
from ..records.host import cpu_description, precision_warning, resolve_precision
from ..records.runio import WriteFailed
# The runner's training and checkpoints (population.py, resume.py); their names stay
# importable from here, the command's module.
from .population import PopulationTrainer, Trainer, population_memory, run_streams

__all__ = ['PopulationTrainer', 'Trainer', 'population_memory', 'run_streams', 'main',
           'build_parser', 'config_from_args']


def build_parser():
    p = argparse.ArgumentParser(prog='python -m dexr_ros.train',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--config', help='YAML file with RunConfig fields (flags override it)')
    # Every RunConfig field's flag, from the one table the bringup and the nodes share.
    add_run_flags(p)
    p.add_argument('--paper-truncation', action='store_true',
                   help="use the task's A.5 truncation schedule even if --config sets one "
                   '(the default otherwise)')
    p.add_argument('--seeds', type=int, nargs='+',
                   help='train one member per seed (x --betas) as one population')
    p.add_argument('--betas', type=float, nargs='+',
                   help='train one member per beta (x --seeds) as one population')
    p.add_argument('--precision', choices=(*PRECISIONS, 'auto'),
                   help='matmul precision (default auto: bf16 where the host has AMX or the '
                   'device is a GPU, fp32 elsewhere and for eipo): bf16 keeps fp32 masters, '
                   'Adam state and losses (shown to learn as fp32 does: docs/results.md, '
                   'bf16-check)')
    p.add_argument('--device', help='cpu (default) or cuda')
    p.add_argument('--out', help='run directory (default runs/<task>-<algorithm>-s<seed>); '
                   'for a population, the folder of its members (default runs/)')
    p.add_argument('--resume', metavar='RUN_DIR',
                   help='continue an interrupted run (any member of a population resumes all '
                   'of it) from its last checkpoint; with --steps, a finished run goes on '
                   'to that larger budget; other options are ignored')
    add_replay_flags(p)
    p.add_argument('--no-progress', action='store_true')
    return p


def config_from_args(args):
    """The run's config, by the one resolver (core/resolve.py): RunConfig defaults < the
    --config file < flags, the task's A.1 warm-up and A.5 schedule where neither sets them.
    A run directory's config.yaml also says how it trained (precision, device): taken unless
    a flag says otherwise."""
    values = {}
    if args.config:
        with open(args.config) as f:
            values, record = split_record(yaml.safe_load(f) or {}, args.config)
        for k in ('precision', 'device'):
            if getattr(args, k) is None and k in record:
                setattr(args, k, str(record[k]))
        if int(record.get('population', 1)) > 1:
            print(f'note: {args.config} trained as one of {record["population"]} members of '
                  'a population; this single run matches it to float rounding, not bit for '
                  'bit', file=sys.stderr)
    return resolve_run(values, flags_given(args), paper_schedule=args.paper_truncation)


def population_from_args(args, cfg):
    """(member configs, run directories): the cartesian product of --seeds and --betas."""
    seeds = args.seeds if args.seeds is not None else [cfg.seed]
    betas = args.betas if args.betas is not None else [cfg.agent.beta]
    if len(seeds) == 0 or len(betas) == 0:
        raise ValueError('a population needs at least one member (K = 0)')
    cfgs = [replace(cfg, seed=s, agent=replace(cfg.agent, beta=b)).validate()
            for b in betas for s in seeds]
    if len(cfgs) == 1:
        c = cfgs[0]
        return cfgs, [Path(args.out or f'runs/{c.task}-{c.agent.algorithm}-s{c.seed}')]
    root = Path(args.out or 'runs')
    tag = '-b{beta:g}' if len(betas) > 1 else ''
    dirs = [root / (f'{c.task}-{c.agent.algorithm}' + tag.format(beta=c.agent.beta)
                    + f'-s{c.seed}') for c in cfgs]
    return cfgs, dirs


def eipo_trainer(args, cfgs, outs):
    """EIPO's runner, refusing or naming what does not apply to it (one line each)."""
    from .onpolicy import EipoTrainer
    if len(cfgs) > 1:
        raise ValueError('eipo trains one run at a time: give one --seeds / --betas value '
                         '(populations stack the TD3 family)')
    if args.replay_from:
        raise ValueError('eipo learns on-policy: --replay-from (off-policy data) does not apply')
    if args.precision != 'fp32' or args.device != 'cpu' or args.impl:
        raise ValueError('eipo has no --precision, --device or --impl choice (fp32 on the CPU)')
    ignored = [f'--{n.replace("_", "-")}' for n in ('truncation_p', 'truncation_p_final',
                                                    'truncation_decay_start',
                                                    'truncation_decay_steps', 'paper_truncation')
               if getattr(args, n) not in (None, False)]
    if ignored:
        print(f'note: eipo has no truncation schedule; {", ".join(ignored)} ignored',
              file=sys.stderr)
    return EipoTrainer(cfgs[0], outs[0], progress=not args.no_progress)


def _train(trainer):
    """Summaries, one per member (EIPO's runner trains one run)."""
    if not isinstance(trainer, PopulationTrainer):
        return [trainer.train()]
    return trainer.train()


def main(argv=None):
    args = build_parser().parse_args(argv)
    if args.resume:
        return resume_main(args)
    try:
        replay_check = None
        if args.replay_key_dir:
            if not args.replay_from:
                raise ValueError('--replay-key-dir names the keys of a --replay-from bag; '
                                 'give the bag too')
            # Each row's tag against its actor's key, as the learner node checks the topic's.
            from ..security.auth import bag_tag_check
            replay_check = bag_tag_check(args.replay_key_dir)
        cfg = config_from_args(args)
        args.device = args.device or 'cpu'
        args.precision = args.precision or 'auto'           # issue 31, goal 3
        if args.precision == 'auto':
            args.precision = resolve_precision('auto', args.device,
                                               cfg.agent.algorithm in ON_POLICY, cfg.agent.impl)
            print(f'precision auto: {args.precision} ({cpu_description()}, device '
                  f'{args.device})', flush=True)
        slow = precision_warning(args.precision, args.device)
        if slow:
            print(f'warning: {slow}', file=sys.stderr, flush=True)
        cfgs, outs = population_from_args(args, cfg)
        if cfg.agent.algorithm in ON_POLICY:
            trainer = eipo_trainer(args, cfgs, outs)
        else:
            trainer = PopulationTrainer(
                cfgs, outs, progress=not args.no_progress, precision=args.precision,
                device=args.device, say=lambda m: print(f'[population] {m}', flush=True),
                replay_from=args.replay_from, replay_check=replay_check)
    except (ValueError, TypeError, OSError, MemoryError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    try:
        results = _train(trainer)
    except KeyboardInterrupt:
        print(f'interrupted: checkpoint kept; continue with python -m dexr_ros.train --resume '
              f'{outs[0]}', file=sys.stderr)
        return 130
    except WriteFailed as e:
        return write_failed(e, outs[0])
    report(results, outs)
    return 0


def write_failed(error, out):
    """A full disk (or a lost mount) stops the run cleanly: one line, the last good checkpoint
    kept (files are replaced atomically, the replay before the checkpoint that names it)."""
    print(f'error: {error}; the run stopped, its last checkpoint kept: free space, then '
          f'python -m dexr_ros.train --resume {out}', file=sys.stderr)
    return 1


def resume_main(args):
    try:
        trainer = PopulationTrainer.resume([args.resume], progress=not args.no_progress,
                                           steps=args.steps)
    except (ValueError, OSError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    print(f'[resume] {trainer.k} member(s) from step {trainer.t} to {trainer.cfg.steps}',
          flush=True)
    if args.steps is not None and trainer.schedules[0].end < trainer.cfg.steps:
        print(f'note: p keeps the schedule of the first budget (it reaches its floor at step '
              f'{trainer.schedules[0].end}, sooner than in a run given this budget from the '
              'start)', file=sys.stderr)
    try:
        results = trainer.train()
    except KeyboardInterrupt:
        print(f'interrupted again: checkpoint kept; --resume {args.resume} continues',
              file=sys.stderr)
        return 130
    except WriteFailed as e:
        return write_failed(e, args.resume)
    report(results, trainer.out_dirs)
    return 0


def report(results, outs):
    for summary, out in zip(results, outs):
        final = summary['final_eval']
        msg = f"done: {summary['env_steps']} steps, {summary['episodes']} episodes in " \
              f"{summary['wall_seconds']:.0f} s; run directory {out}"
        if final:
            msg += f"; final eval return {final['mean_return']:.3f}"
            if not math.isnan(final['success_rate']):
                msg += f", success {final['success_rate']:.2f}"
        print(msg)
    return 0


if __name__ == '__main__':
    sys.exit(main())
