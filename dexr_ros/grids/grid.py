"""Run a grid of in-process training runs in parallel, resume it, and aggregate it.

    python -m dexr_ros.experiments run config/experiments/small.yaml [--workers 2]
    python -m dexr_ros.experiments status config/experiments/small.yaml   # while it runs
    python -m dexr_ros.experiments figures runs/grid-small

A grid file lists cells (tasks x algorithms x intrinsic models x beta x truncation schedules)
and a budget; every combination runs once per seed in its own run directory
<root>/<task>/<variant>/s<seed>. With `population: K` in the grid file, runs of one shape
(task, algorithm, intrinsic, sizes, budget) train K at a time as one population job
(runners/population.py PopulationTrainer); `precision: bf16` (the grid's, or a cell's list, e.g.
[fp32, bf16] side by side) runs their matmuls in bf16. A run
that finished wrote summary.json and is never redone, so an interrupted grid resumes where it
stopped (a job re-runs only its unfinished members): a population job whose members all hold
checkpoints of that same job continues from them; any other unfinished run starts afresh.
`config:` (RunConfig fields, or the path of a run's config.yaml) is what every cell builds on;
a cell's entries and the grid's settings go on top of it, resolved as `train --config` resolves
its file and flags (grids/cells.py).
"""
import argparse
import json
import multiprocessing
import os
import shutil
import signal
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import replace
from pathlib import Path

import yaml

from ..core.config import RunConfig, from_dict, to_dict
from ..nodes.domains import claim_domain
from ..records.host import cpu_description
from .cells import NO_INTRINSIC, expand_grid, pack_jobs, run_config, selected, via_ros_config


def run_via_ros(spec, out):
    """Train one RunSpec through the ROS graph: the bringup, its three node processes."""
    import subprocess
    out.mkdir(parents=True, exist_ok=True)
    # The same RunConfig the in-process path trains (the bringup gives each node its part).
    config = out / 'bringup.yaml'
    config.write_text(yaml.safe_dump(via_ros_config(spec)))
    # Its own ROS domain, held while the cell runs, discovery on this machine only: parallel
    # cells (and test suites, benchmarks) never meet.
    start = time.monotonic()
    with claim_domain() as claim, open(out / 'bringup.log', 'w') as log:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
                   ROS_DOMAIN_ID=str(claim.domain_id))
        code = subprocess.call([sys.executable, '-m', 'dexr_ros.bringup', '--config',
                                str(config), '--out', str(out), '--no-progress'],
                               stdout=log, stderr=subprocess.STDOUT, env=env)
    if code != 0:
        raise RuntimeError(f'bringup exited with {code}; see {out / "bringup.log"}')
    from ..reporting.runs import dedup_last, read_csv
    evals = dedup_last(read_csv(out / 'evaluations.csv'))
    final = {k: float(v[-1]) for k, v in evals.items()} if evals else {}
    return {'env_steps': spec.steps, 'wall_seconds': time.monotonic() - start,
            'final_eval': final}


def _finish(spec, out, summary):
    summary.update({'task': spec.task, 'algorithm': spec.algorithm,
                    'intrinsic': spec.intrinsic, 'beta': spec.beta, 'seed': spec.seed,
                    'variant': spec.variant, 'truncation': spec.truncation,
                    'via_ros': spec.via_ros, 'precision': spec.precision,
                    'intrinsic_target': spec.intrinsic_target, 'actor': dict(spec.actor),
                    'cpu': cpu_description()})
    tmp = out / 'summary.json.tmp'
    tmp.write_text(json.dumps(summary, indent=1))
    os.replace(tmp, out / 'summary.json')   # written last: its presence means "finished"
    return summary


STOP_MARK = '.interrupted'    # in a grid root while Ctrl-C stops it: queued jobs do not start
_worker_interrupted = False   # this worker took a Ctrl-C: it starts no further job


def _worker_context():
    """Workers start as fresh interpreters: forking the grid's own process once torch has
    started threads or compiled a graph in it (a test session, a notebook) can crash the
    child (a segfault in its first garbage collection was seen so). Not a fork server: its
    workers would write to the streams it was started with, not to the caller's."""
    return multiprocessing.get_context('spawn')


def run_job(specs, root, extend_from=None):
    """Train one job (a population of RunSpecs of one shape, or one via_ros run) in this
    process (a worker); returns the members' summaries. After a Ctrl-C (in this worker, or
    the grid's mark in its root) a queued job is refused instead of started."""
    global _worker_interrupted
    if _worker_interrupted or (Path(root) / STOP_MARK).exists():
        raise RuntimeError('the grid was interrupted before this job started')
    try:
        return _run_job(specs, root, extend_from)
    except KeyboardInterrupt:
        _worker_interrupted = True
        raise


def _run_job(specs, root, extend_from=None):
    from ..runners.population import PopulationTrainer
    outs = [s.directory(root) for s in specs]
    resumable, note = _resumable(specs, outs), {}
    if resumable is not None:        # a retried or re-run job: where its checkpoints left it
        note = {'resumed_at_step': resumable.t}
    old_root = _shorter_runs_in(specs, extend_from) if resumable is None else None
    if old_root is not None:
        resumable = _extended(specs, outs, old_root)
        if resumable is not None:    # wall_seconds is then the continuation's alone
            note = {'continued_from': str(old_root), 'continued_at_step': resumable.t}
    if resumable is not None:
        return [_finish(s, out, {**summary, **note})
                for s, out, summary in zip(specs, outs, resumable.train())]
    for out in outs:
        if out.exists():
            shutil.rmtree(out)       # an unfinished run without a resumable checkpoint restarts
    if specs[0].via_ros:
        return [_finish(specs[0], outs[0], run_via_ros(specs[0], outs[0]))]
    if specs[0].algorithm == 'eipo':
        from ..runners.onpolicy import EipoTrainer
        spec = specs[0]
        summary = EipoTrainer(run_config(spec), outs[0], progress=False).train()
        return [_finish(spec, outs[0], summary)]
    if specs[0].algorithm == 'sb3_td3':
        from .peer_td3 import train_sb3_td3
        spec = specs[0]
        cfg = run_config(replace(spec, algorithm='td3'))
        return [_finish(spec, outs[0], train_sb3_td3(cfg, outs[0]))]
    trainer = PopulationTrainer([run_config(s) for s in specs], outs, progress=False,
                                precision=specs[0].precision, say=_say)
    return [_finish(s, out, summary) for s, out, summary in zip(specs, outs, trainer.train())]


def _say(message):
    print(f'[experiments] {message}', flush=True)    # a worker's line in the grid's log


def _in_process_population(spec):
    """A job PopulationTrainer trains, checkpoints and so can continue."""
    return not (spec.via_ros or spec.algorithm in ('sb3_td3', 'eipo'))


def _resumable(specs, outs):
    """The job's population, continued from its checkpoints, if every member has one from
    this same job (an interrupted grid goes on where it stopped); else None."""
    from ..records.checkpoints import load_checkpoint
    from ..runners.population import PopulationTrainer
    if not _in_process_population(specs[0]):
        return None
    try:
        members = [load_checkpoint(o / 'checkpoint.pt')['resume']['population'] for o in outs]
    except (OSError, KeyError, RuntimeError, ValueError):    # (a format it cannot read)
        return None
    if any(sorted(m) != sorted(str(o) for o in outs) for m in members):
        return None
    trainer = PopulationTrainer.resume(outs, progress=False, say=_say)
    print(f'[experiments] resuming {len(outs)} run(s) of {specs[0].task} {specs[0].algorithm} '
          f'from step {trainer.t}', flush=True)
    return trainer


def _shorter_runs_in(specs, roots):
    """The first of the roots where every run of this job has finished, or None."""
    for root in map(Path, roots or ()):
        if all((s.directory(root) / 'summary.json').is_file() for s in specs):
            return root
    if roots:
        _say(f'{specs[0].task} {specs[0].algorithm}: trained from the start (no --extend-from '
             'root has all its runs finished)')
    return None


def recorded_config(saved):
    """A checkpoint's config as this code reads it (fields added since take their defaults,
    e.g. an actor trunk, so an older run still continues where nothing it ran differs)."""
    return to_dict(from_dict(RunConfig, saved))


def _extended(specs, outs, old_root):
    """The job's population continued from the same runs finished at a smaller budget in
    old_root (copied into the new root), where that equals training them to the new
    budget from the start; else None, with the reason in the log."""
    from ..records.checkpoints import load_checkpoint
    from ..runners.population import PopulationTrainer
    olds = [s.directory(old_root) for s in specs]
    reason = None
    if not _in_process_population(specs[0]):
        reason = 'only in-process off-policy populations can be continued'
    elif not all((o / 'checkpoint.pt').is_file() for o in olds):
        reason = 'not all of its runs kept their checkpoint'
    else:
        ckpts = [load_checkpoint(o / 'checkpoint.pt') for o in olds]
        old_members = [sorted(Path(m).resolve() for m in c.get('resume', {}).get(
            'population', [])) for c in ckpts]
        wanted = sorted(o.resolve() for o in olds)
        for spec, c, members in zip(specs, ckpts, old_members):
            new = to_dict(run_config(spec))
            old = dict(recorded_config(c['config']), steps=new['steps'])
            if members != wanted:
                reason = 'its runs trained in another population there'
            elif c['config']['steps'] >= spec.steps:
                reason = f"they already ran {c['config']['steps']} steps"
            elif c.get('precision', 'fp32') != spec.precision:
                reason = 'they ran in another precision'
            elif old['truncation'] != new['truncation']:
                reason = "the truncation schedule's decay is chosen for the budget (A.5)"
            elif old != new:
                reason = 'their configuration differs from the grid\'s'
            if reason:
                break
    if reason:
        _say(f'{specs[0].task} {specs[0].algorithm}: not continued from {old_root} ({reason}); '
             'trained from the start')
        return None
    for old, out in zip(olds, outs):
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(old, out)
        (out / 'summary.json').unlink()
    trainer = PopulationTrainer.resume(outs, progress=False, say=_say, steps=specs[0].steps)
    _say(f'continuing {len(outs)} run(s) of {specs[0].task} {specs[0].algorithm} from '
         f'{old_root} at step {trainer.t} to {specs[0].steps}')
    return trainer


def is_finished(spec, root, kept=None):
    """A run that wrote summary.json in the root, or whose kept files (the grid's `kept:`
    folder, committed with the results page) hold one: a grid resumes from what the
    repository holds on a machine that has lost its run directories."""
    return (spec.directory(root) / 'summary.json').is_file() or \
        (kept is not None and (spec.directory(kept) / 'summary.json').is_file())


def keep_finished(specs, root, kept):
    """Copy the small files of these finished runs into the kept folder (report.keep_data:
    CSVs, config, summary, host; logs gzipped), for git."""
    from ..reporting.report import keep_data
    from ..reporting.runs import load_runs
    runs = [r for s in specs if (s.directory(root) / 'summary.json').is_file()
            for r in load_runs(s.directory(root))]
    keep_data(root, runs, None, kept)
    if (Path(root) / 'grid.yaml').is_file():     # the grid beside its data, as the report keeps it
        shutil.copy2(Path(root) / 'grid.yaml', Path(kept) / 'grid.yaml')
    return len(runs)


def _load_grid(grid_path, root=None):
    """(grid dict, root, its RunSpecs); a bad grid file is refused before anything is written."""
    try:
        grid = yaml.safe_load(Path(grid_path).read_text())
    except OSError as e:
        raise ValueError(f'cannot read the grid file {grid_path}: {e.strerror}') from None
    except yaml.YAMLError as e:
        raise ValueError(f'the grid file {grid_path} is not YAML: {e}') from None
    specs = expand_grid(grid)
    return grid, Path(root or grid.get('root') or f'runs/grid-{Path(grid_path).stem}'), specs


def grid_status(grid_path, root=None):
    """Lines saying where each job of a grid stands: finished, at which step (with its last
    window's rate and the time left at it), or not started. Reads the runs' train.csv only,
    so it is safe beside a running grid."""
    from ..records.runio import progress_of, time_left
    grid, root, specs = _load_grid(grid_path, root)
    jobs = pack_jobs(specs, int(grid.get('population', 1)))
    kept = grid.get('kept')
    finished = sum(is_finished(s, root, kept) for s in specs)
    lines = [f'{root}: {len(specs)} runs in {len(jobs)} job(s), {finished} finished']
    for job in jobs:
        head = job[0]
        name = f'{head.task} {head.variant} s{head.seed}' if len(job) == 1 else (
            f'{head.task} {head.algorithm}'
            + (f' ({head.intrinsic})' if head.algorithm not in NO_INTRINSIC else '')
            + (f' {head.precision}' if head.precision != 'fp32' else '') + f' x{len(job)}')
        todo = [s for s in job if not is_finished(s, root, kept)]
        if not todo:
            lines.append(f'  {name}: finished')
            continue
        progress = [progress_of(s.directory(root)) for s in todo]
        step = min(p[0] for p in progress)
        if step == 0:
            lines.append(f'  {name}: not started' if len(todo) == len(job) else
                         f'  {name}: {len(job) - len(todo)} finished, the rest not started')
            continue
        rate = progress[0][1]
        eta = time_left(head.steps - step, rate)
        lines.append(f'  {name}: step {step} of {head.steps} ({100 * step / head.steps:.0f}%)'
                     + (f', {rate:.1f} steps/s in its last window, {eta} at that rate'
                        if eta else '') + _stalled(todo[0].directory(root), rate))
    return lines


def _stalled(run_dir, rate):
    """'; nothing logged for 2h05m: not running?' where a run's train.csv has not grown for
    three of its log windows (10 minutes at least), else ''. A grid's runs log every 1000
    steps; status cannot see the process, so the age of its last log is what tells."""
    age = time.time() - (run_dir / 'train.csv').stat().st_mtime
    if age < max(600.0, 3 * RunConfig.log_every / rate if rate else 0.0):
        return ''
    return f'; nothing logged for {age // 3600:.0f}h{age % 3600 // 60:02.0f}m: not running?'


def grid_pace(done, jobs, elapsed):
    """'3 of 12 jobs done, ~4h30m left at this pace': the jobs ended since this start, and the
    rest at their mean wall time (with the workers' parallelism in it)."""
    from ..records.runio import time_left
    left = time_left(jobs - done, done / elapsed if elapsed > 0 else 0.0)
    return f'{done} of {jobs} jobs done' + (f', {left} at this pace' if left else '')


def run_grid(grid_path, root=None, workers=None, extend_from=None, ray_address=None,
             only=None):
    """Run (or resume) a grid, or the runs of it that `only` names (cells.selected): on a
    local process pool of `workers`, or with `ray_address` on a Ray cluster
    (grids/ray_grid.py). Returns (root, failures)."""
    grid, root, specs = _load_grid(grid_path, root)
    kept = grid.get('kept')
    todo = [s for s in specs if not is_finished(s, root, kept)]
    jobs = pack_jobs(todo, int(grid.get('population', 1)))
    if only:
        # Packed before the choice: a chosen run's whole population runs with it, so that a
        # checkpoint's population is always its job's, with --only or without.
        chosen = set(selected(specs, only))
        jobs = [job for job in jobs if chosen.intersection(job)]
        todo = [s for job in jobs for s in job]
        specs = [s for s in specs if s in chosen or s in todo]
    # Largest jobs first, so that a population does not start last and run alone.
    jobs = sorted(jobs, key=len, reverse=True)
    if ray_address and workers:
        print('[experiments] note: --workers is for the local pool; on Ray every job asks '
              'the cluster for its CPUs', file=sys.stderr)
    workers = workers or max(1, min(len(jobs), os.cpu_count() or 1))
    where = f'Ray cluster {ray_address}' if ray_address else f'{workers} worker(s)'
    print(f'[experiments] {len(specs)} runs in {root}: {len(specs) - len(todo)} finished, '
          f'{len(todo)} to run as {len(jobs)} job(s) on {where}', flush=True)
    root.mkdir(parents=True, exist_ok=True)
    (root / STOP_MARK).unlink(missing_ok=True)
    (root / 'grid.yaml').write_text(yaml.safe_dump(grid, sort_keys=False))
    start = time.monotonic()
    failures = []
    done = jobs_done = 0

    def report(job, results, error):
        nonlocal done, jobs_done
        jobs_done += 1
        if error is not None:
            failures.extend((spec, error) for spec in job)
            for spec in job:
                print(f'[experiments] FAILED {spec.task} {spec.variant} s{spec.seed}: {error}',
                      file=sys.stderr, flush=True)
            return
        if kept:
            keep_finished(job, root, kept)
            print(f'[experiments] kept {len(job)} finished run(s) in {kept}', flush=True)
        for spec, res in zip(job, results):
            done += 1
            final = res.get('final_eval', {})
            print(f'[experiments] {done}/{len(todo)} {spec.task} {spec.variant} '
                  f"s{spec.seed}: return {final.get('mean_return', float('nan')):.3f}, "
                  f"success {final.get('success_rate', float('nan')):.2f} "
                  f'({time.monotonic() - start:.0f} s elapsed)', flush=True)
        print(f'[experiments] {grid_pace(jobs_done, len(jobs), time.monotonic() - start)}',
              flush=True)

    def interrupted():
        print(f'[experiments] interrupted after {time.monotonic() - start:.0f} s: running jobs '
              'kept their checkpoints; the same command resumes the grid', file=sys.stderr,
              flush=True)
        return SystemExit(130)

    if ray_address:
        from .ray_grid import run_jobs
        try:
            run_jobs(run_job, jobs, root, extend_from, ray_address, report, root / STOP_MARK)
        except KeyboardInterrupt:
            raise interrupted() from None
        (root / STOP_MARK).unlink(missing_ok=True)
        return root, failures
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=_worker_context())
    try:
        futures = {pool.submit(run_job, job, root, extend_from): job for job in jobs}
        for fut in as_completed(futures):
            try:
                results = fut.result()
            except Exception as e:  # noqa: BLE001 - report every failed job, keep the rest
                report(futures[fut], None, e)
            else:
                report(futures[fut], results, None)
    except KeyboardInterrupt:
        # Ctrl-C: the running jobs checkpoint at their next step (the signal reaches them too,
        # or is passed on here); the queued ones are dropped, not started.
        (root / STOP_MARK).touch()
        for proc in list(getattr(pool, '_processes', {}).values()):
            if proc.is_alive():
                os.kill(proc.pid, signal.SIGINT)
        pool.shutdown(wait=True, cancel_futures=True)
        raise interrupted() from None
    pool.shutdown(wait=True)
    (root / STOP_MARK).unlink(missing_ok=True)
    return root, failures


def main(argv=None):
    ap = argparse.ArgumentParser(prog='python -m dexr_ros.experiments',
                                 description=__doc__.split('\n\n')[0])
    sub = ap.add_subparsers(dest='cmd', required=True)
    r = sub.add_parser('run', help='run (or resume) a grid, then draw its figures')
    r.add_argument('grid', help='grid YAML, e.g. config/experiments/small.yaml')
    r.add_argument('--out', '--root', dest='root',
                   help='the grid root, where the run directories go (default runs/grid-<name>)')
    r.add_argument('--workers', type=int, help='parallel runs (default: number of cores)')
    r.add_argument('--ray', metavar='ADDRESS', nargs='?', const='auto',
                   help="run the jobs as tasks on a Ray cluster started with Ray's own tools: "
                   "'auto' (the default with --ray), 'ray://head:10001' or a head 'host:port'; "
                   'the grid root must be on a filesystem every node mounts (docs/ray.md)')
    r.add_argument('--no-figures', action='store_true')
    r.add_argument('--extend-from', metavar='ROOT', action='append',
                   help="a grid root whose finished runs of the same cells, at a smaller "
                   "budget, continue to this grid's budget instead of starting over (where "
                   'nothing else depends on the budget); may be given more than once')
    r.add_argument('--only', nargs='+', metavar='PATTERN', help="run only the runs named "
                   "'<task>/<variant>/s<seed>' that match a pattern ('PointMaze-LargeUMaze/*', "
                   "'*/td3*'); the rest stay to run later")
    st = sub.add_parser('status', help="where each job of a grid stands (finished, at which "
                        'step, how long is left); safe while the grid runs')
    st.add_argument('grid')
    st.add_argument('--out', '--root', dest='root', help='the grid root (default as for run)')
    f = sub.add_parser('figures', help='aggregate run directories and draw the figures')
    f.add_argument('root')
    # --out is the grid root in run and status; the figures' folder has its own name.
    f.add_argument('--figures-dir', help='figure directory (default <root>/figures)')
    args = ap.parse_args(argv)
    from ..reporting import figures
    try:
        if args.cmd == 'status':
            print('\n'.join(grid_status(args.grid, args.root)))
            return 0
        if args.cmd == 'run':
            root, failures = run_grid(args.grid, args.root, args.workers, args.extend_from,
                                      args.ray, args.only)
    except ValueError as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    if args.cmd == 'run':
        if not args.no_figures:
            for path in figures.make_all(root):
                print(f'[experiments] wrote {path}')
        return 1 if failures else 0
    for path in figures.make_all(Path(args.root), args.figures_dir):
        print(f'[experiments] wrote {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
