"""Start and supervise the dexr_ros node processes (a Python script, not ROS launch).

    python -m dexr_ros.bringup [--config FILE] [--task T] [--algorithm A] [--steps N] ...

One process per node: the learner, and per actor a sim and a policy (namespaced /actor_<i>
when there are several). Each gets its own section of the params file. Progress comes from
the learner's status; the run ends when the learner reports its step budget spent, or on
Ctrl-C: every child is stopped in order (actors first, then the learner, which writes the final
checkpoint) and the exit code is 0. If a child dies, the bringup says which and why, stops the
rest and exits 1. It imports neither the core's models nor the nodes' internals: only rclpy,
the message types (to watch progress) and the core's plain config tables (per-task defaults).
"""
import argparse
import copy
import os
import shutil
import signal
import sys
from pathlib import Path

import yaml

from ..core.config import ON_POLICY, PRECISIONS
from ..core.options import add_replay_flags, add_run_flags, get_path
from ..nodes.exits import NO_RESTART, WRITE_FAILED
from .children import STOP_SIGNALS, start_children, stop_children
from .network import links_with_carrier
from .params import ConfigError, resolve_graph
from .watch import Monitor, supervise


def default_config_path():
    # A checkout (or an editable install): <repo>/config, two folders above nodes/.
    here = Path(__file__).resolve().parents[2] / 'config' / 'default.yaml'
    if here.is_file():
        return here
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('dexr_ros')) / 'config' / 'default.yaml'
    except Exception:  # noqa: BLE001 - any lookup failure means "not installed that way"
        return here


def build_parser():
    p = argparse.ArgumentParser(
        prog='python -m dexr_ros.bringup',
        description='Train DEXR (or a baseline) as a graph of rclpy nodes: sim, policy, learner.')
    p.add_argument('--config', help='a run configuration: RunConfig fields, as train takes '
                   "(a run's own config.yaml included), or a ROS params file with a section "
                   f'per node (default: {default_config_path()}); flags override it')
    # Every RunConfig field that applies to the graph: the same flags as train's, from one
    # table (core/options.py), each given to the node that owns it.
    add_run_flags(p, graph=True)
    p.add_argument('--precision', choices=(*PRECISIONS, 'auto'),
                   help="the learner's matmul precision (default auto: bf16 where the host "
                   'has AMX, fp32 elsewhere and for eipo); the learner node trains on the CPU')
    add_replay_flags(p)
    p.add_argument('--actors', type=int, default=1,
                   help='sim+policy pairs (default 1); with --role learner: all the run has, '
                   'on every host; with --role actors: the ones this host starts')
    p.add_argument('--role', choices=['all', 'learner', 'actors'], default='all',
                   help='all (default): the whole graph here; learner: only the learner; '
                   'actors: only sim+policy pairs, for a learner on another host')
    p.add_argument('--first-actor', type=int, default=0,
                   help='--role actors: id of this host\'s first actor (ids first..first+N-1)')
    p.add_argument('--key-dir', help="--role actors: a directory with the learner host's "
                   "<run dir>/keys/learner.pub and this host's actors' actor-<i>.key (mode "
                   "0600); other roles make the run's keys in <run dir>/keys")
    p.add_argument('--discovery', choices=['localhost', 'subnet'], default='localhost',
                   help='DDS discovery: this machine only (default) or the local subnet; '
                   'ROS_STATIC_PEERS in the environment adds peers beyond it')
    p.add_argument('--out', help='run directory (default runs/ros-<task>-<algorithm>-s<seed>)')
    p.add_argument('--resume', metavar='RUN_DIR',
                   help="continue an interrupted run from RUN_DIR's checkpoint, with its "
                   'parameters (params/resolved.yaml) and key')
    p.add_argument('--respawn', type=int, default=3,
                   help='restarts of each dead node before the run is stopped (default 3; a '
                   'learner restarts from its last checkpoint)')
    p.add_argument('--record', nargs='?', const='', metavar='DIR',
                   help="record the run's topics as a rosbag2 bag (MCAP) in DIR (default "
                   '<run dir>/bag): observations, actions, transitions, episodes, evaluations, '
                   'learner status, diagnostics')
    p.add_argument('--record-weights', action='store_true',
                   help='with --record, the policy weights too (large)')
    p.add_argument('--world', choices=['sim', 'robot'], default='sim',
                   help="sim (default): each actor's sim node steps the task's env; robot: "
                   'each actor trains through standard topics instead, a MuJoCo stand-in robot '
                   '(joint_states, commands, reset) and the robot adapter in the sim\'s place '
                   '(Hopper, Walker2d, HalfCheetah; docs/deploy.md)')
    p.add_argument('--no-progress', action='store_true', help='plain log lines, no bar')
    return p


def recorded_topics(actors, role='all', first_actor=0, weights=False):
    """'name=pkg/msg/Type' of the topics --record writes (actors' own topics by namespace)."""
    named = actors > 1 or role == 'actors'
    spaces = [f'/actor_{i}' if named else '' for i in range(first_actor, first_actor + actors)]
    out = [f'{ns}/{t}=dexr_msgs/msg/{m}' for ns in spaces
           for t, m in (('observation', 'Observation'), ('action', 'Action'))]
    out += [f'/{t}=dexr_msgs/msg/{m}' for t, m in (
        ('transition', 'Transition'), ('episode', 'EpisodeSummary'),
        ('evaluation', 'EvaluationResult'), ('learner_status', 'LearnerStatus'))]
    out.append('/diagnostics=diagnostic_msgs/msg/DiagnosticArray')
    if weights:
        out.append('/policy_weights=dexr_msgs/msg/PolicyWeights')
    return out


def resolve_params(args):
    """(per-node parameter dicts, run directory, RunConfig) of the config file and the
    command line, by the one resolver (supervisor/params.py, core/resolve.py)."""
    if args.resume:
        run = Path(args.resume)
        if not (run / 'checkpoint.pt').is_file():
            raise SystemExit(f'error: nothing to resume in {run}: it has no checkpoint.pt')
        args.out = str(run)
        # The run's own configuration: a graph run's node parameters, else the RunConfig an
        # in-process run recorded (flags still go on top: --steps takes it further).
        if not args.config:
            for own in (run / 'params' / 'resolved.yaml', run / 'config.yaml'):
                if own.is_file():
                    args.config = str(own)
                    break
        if not args.key_dir and (run / 'keys').is_dir():
            args.key_dir = str(run / 'keys')
    if args.actors < 1:
        raise SystemExit('error: --actors must be >= 1')
    path = Path(args.config) if args.config else default_config_path()
    try:
        cfg, params = resolve_graph(path, args)
    except ConfigError as e:
        raise SystemExit(f'error: {e}')
    learner = params['learner']
    for key in ('precision', 'replay_from', 'replay_key_dir'):
        if getattr(args, key) is not None:
            learner[key] = getattr(args, key)
    learner['actors'] = args.actors       # transitions from any other actor id are refused
    if args.resume:
        learner['resume'] = True
        if cfg.agent.algorithm not in ON_POLICY:
            params['policy']['resume'] = True
    out = Path(args.out or f'runs/ros-{cfg.task}-{cfg.agent.algorithm}-s{cfg.seed}')
    learner['run_dir'] = str(out)
    if args.resume:
        check_resumable(out, cfg)
    return params, out, cfg


def check_resumable(run, cfg):
    """Refuse, in one line and before anything is written, a checkpoint the learner could not
    continue under `cfg` (a format this code does not read, another task or network shape)."""
    from ..core.config import RunConfig, from_dict
    from ..records.checkpoints import load_checkpoint
    try:
        trained = from_dict(RunConfig, load_checkpoint(run / 'checkpoint.pt')['config'])
    except ValueError as e:
        raise SystemExit(f'error: {e}')
    # The networks' sizes of the run's algorithm (the on-policy learner node records its
    # widths in td3.hidden too: only eipo's own are compared for eipo).
    shape = ('task', 'agent.algorithm') + (
        ('agent.eipo.hidden',) if cfg.agent.algorithm in ON_POLICY else
        ('agent.intrinsic.model', 'agent.td3.hidden', 'agent.intrinsic.hidden', 'agent.actor'))
    differ = [p for p in shape if get_path(trained, p) != get_path(cfg, p)]
    if differ:
        raise SystemExit(f'error: {run} trained ' + ', '.join(
            f'{p} {get_path(trained, p)!r}' for p in differ) + ', not ' + ', '.join(
            f'{get_path(cfg, p)!r}' for p in differ) + ': resume it with its own '
            'configuration (leave out --config and those flags)')


def catch_stop_signals():
    """SIGINT, SIGTERM and SIGHUP all ask for a clean stop; returns the state they set."""
    stop = {'signal': None}

    def handler(signum, _frame):
        if stop['signal'] is None:
            stop['signal'] = signum
    for signum in STOP_SIGNALS:
        signal.signal(signum, handler)
    return stop


# The bringup's wake-up period. It woke for every LearnerStatus (one per transition) and
# redrew its progress bar each time: ~10% of a core at 90 steps/s, taken from the learner.


def report_write_failed(child, out):
    """The one line of a node that could not write its run files: its own error line (the
    file and why) where its log holds it, else the disk's free space."""
    error = next((line.removeprefix('error: ').split('; the node stopped')[0]
                  for line in reversed(child.tail(40).splitlines())
                  if line.startswith('error:')),
                 f'its log could not be written either, {free_kib(out)} KiB free')
    print(f'[bringup] {child.name} {NO_RESTART[WRITE_FAILED]}: {error}; the run stopped, its '
          f'last checkpoint kept: free space, then bringup --resume {out}', file=sys.stderr,
          flush=True)


def free_kib(path):
    try:
        return shutil.disk_usage(path).free // 1024
    except OSError:
        return '?'


def take_back(out, found):
    """A resumed run whose learner never started: remove what this start added to its
    directory (params/, logs/, ...; their last lines were printed), so that it is as found."""
    added = sorted(set(os.listdir(out)) - found)
    for name in added:
        path = out / name
        shutil.rmtree(path) if path.is_dir() and not path.is_symlink() else path.unlink()
    if added:
        print(f'[bringup] the run did not start: removed what this start added to {out} '
              f'({", ".join(added)})', file=sys.stderr, flush=True)


def discovery_env(mode):
    """ROS 2's own discovery variables: localhost-only unless asked (ROS_STATIC_PEERS, if set,
    passes through to every child)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET' if mode == 'subnet' else 'LOCALHOST'


def main(argv=None):
    args = build_parser().parse_args(argv)
    params, out, _ = resolve_params(args)
    # A resumed run's directory as it was found: a start that fails takes back what it added.
    found = set(os.listdir(out)) if args.resume else None
    (out / 'params').mkdir(parents=True, exist_ok=True)
    with open(out / 'params' / 'resolved.yaml', 'w') as f:
        yaml.safe_dump({k: {'ros__parameters': v} for k, v in copy.deepcopy(params).items()},
                       f, sort_keys=False)
    learner = params['learner']
    if args.role == 'actors' and not args.key_dir:
        raise SystemExit("error: --role actors needs the run's keys: --key-dir <a directory with "
                         "the learner host's <run dir>/keys/learner.pub and actor-<i>.key for "
                         "this host's actors (mode 0600)>")
    if args.first_actor < 0 or (args.role != 'actors' and args.first_actor):
        raise SystemExit('error: --first-actor is for --role actors, and must be >= 0')
    discovery_env(args.discovery)
    # The links a restarted node must find carrying again (only the subnet mode leaves lo).
    links = frozenset(links_with_carrier()) if args.discovery == 'subnet' else frozenset()
    print(f"[bringup] {learner['algorithm']} on {learner['task']}: {learner['steps']} steps, "
          f"{args.actors} actor(s), role {args.role}, discovery {args.discovery}"
          f"{' + ROS_STATIC_PEERS' if os.environ.get('ROS_STATIC_PEERS') else ''}; "
          f'run directory {out}', flush=True)
    stop = catch_stop_signals()   # before any child exists: no signal can orphan one
    # The run's keys: files in a 0700 directory, named in each node's parameters (no key ever
    # goes into a params file or onto a topic; docs/protocol.md says who holds which).
    from ..security.auth import AuthError, Keyring, create_run_keys, write_actor_keys
    ids = range(args.first_actor, args.first_actor + args.actors)
    try:
        if args.role == 'actors':
            key_dir = Path(args.key_dir)
        else:
            key_dir = create_run_keys(Path(args.key_dir) if args.key_dir else out / 'keys')
            write_actor_keys(key_dir, ids)
        signer = Keyring.from_dir(key_dir, 'monitor', ids)
    except AuthError as e:
        raise SystemExit(f'error: {e}')
    if args.role == 'learner':
        print(f'[bringup] each actor host needs {key_dir / "learner.pub"} and the actor-<i>.key '
              f'files of its actors from {key_dir}/, copied into one directory (the keys mode '
              '0600): start it with --role actors --first-actor <i> --key-dir <that directory>',
              flush=True)
    for name in params:
        params[name]['key_dir'] = str(key_dir.resolve())
    children = []
    try:
        monitor = Monitor(signer)
        record = None
        if args.record is not None:
            bag = Path(args.record) if args.record else out / 'bag'
            record = (bag, recorded_topics(args.actors, args.role, args.first_actor,
                                           args.record_weights))
            params['sim']['subscribers'] = 2      # the learner (the policy) and the recorder
            params['policy']['subscribers'] = 2   # the sim and the recorder
        children = start_children(params, out, args.actors, args.role, args.first_actor,
                                  record, args.world)
        try:
            reason, dead = supervise(children, monitor, learner['steps'],
                                     not args.no_progress, stop, args.respawn, links)
        finally:
            monitor.close()
    finally:
        if sys.exc_info()[0] is not None:
            stop_children(children)   # an error of the bringup's own: stop, then report it
    if reason == 'died' and dead.proc.returncode != WRITE_FAILED:
        print(f'[bringup] {dead.name} exited with code {dead.proc.returncode}; stopping the '
              f'others. Last lines of {dead.log_path}:\n{dead.tail()}', file=sys.stderr,
              flush=True)
    stop_children(children)   # further stop signals are absorbed by the handler meanwhile
    # A full disk, during the run or at the stop (the learner's last checkpoint, the bag's
    # end): one line, what failed and what to do.
    full = [c for c in ([dead] if reason == 'died' else []) + children
            if c.proc.returncode == WRITE_FAILED]
    if full:
        report_write_failed(full[0], out)
        return 1
    if reason == 'died':
        if found is not None and monitor.status is None:
            take_back(out, found)
        return 1
    print(f'[bringup] {reason}: all nodes stopped; checkpoint and metrics in {out}', flush=True)
    return STOP_SIGNALS.get(stop['signal'], 0)


if __name__ == '__main__':
    sys.exit(main())
