"""The ROS graph's overhead: env steps/s through sim+policy+learner processes against the
in-process loop with the same policy, and the weights-to-action latency.

    python -m dexr_ros.benchmarks.graph [--task PointMaze-MediumUMaze] [--steps 3000]
    python -m dexr_ros.benchmarks.graph --learning | --messages | --monitor

Both sides use the same actors ((256, 256), dexr) and no learning (the learner only stores
transitions and reports status, so lockstep still applies). Numbers, not asserts.
"""
import argparse
import itertools
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from ..core.collection import ActingPolicy, make_actors
from ..core.config import TruncationConfig
from ..core.serialization import pack
from ..core.tasks import make_task
from ..core.truncation import TruncationSchedule
from ..nodes.domains import process_domain
from ..records.host import cpu_description
from .learner import interleaved


def in_process_steps_per_second(task, steps, hidden):
    torch.set_num_threads(1)
    env = make_task(task)
    high = env.action_space.high.astype(np.float32)
    actors = make_actors('dexr', env.observation_space.shape[0], env.action_space.shape[0],
                         high, hidden)
    policy = ActingPolicy('dexr', actors, TruncationSchedule(TruncationConfig()), high)
    obs, _ = env.reset(seed=0)
    policy.begin_episode()
    start = time.perf_counter()
    for _ in range(steps):
        action, _ = policy.step(obs)
        obs, _, term, trunc, _ = env.step(action)
        if term or trunc:
            obs, _ = env.reset()
            policy.begin_episode()
    return steps / (time.perf_counter() - start)


def graph_steps_per_second(task, steps, hidden, max_lag, workdir):
    """Run the bringup with no learning; time the learner's processed count from 10% to 100%."""
    import rclpy
    from dexr_msgs.msg import LearnerStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    config = workdir / 'graph.yaml'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': task, 'algorithm': 'dexr', 'hidden': hidden,
                                        'steps': steps, 'start_steps': steps + 1,
                                        'eval_every': 0, 'eval_episodes': 0, 'threads': 1}},
        'policy': {'ros__parameters': {'start_steps': 0}},
        'sim': {'ros__parameters': {'max_lag': max_lag}}}))
    rclpy.init()
    node = rclpy.create_node('bench_graph')
    marks = {}

    def on_status(msg):
        for frac in (0.1, 1.0):
            if msg.trained_steps >= frac * steps and frac not in marks:
                marks[frac] = (time.perf_counter(), msg.trained_steps)

    node.create_subscription(LearnerStatus, '/learner_status', on_status, QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                             '--out', str(workdir / 'graph_run'), '--no-progress'],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while proc.poll() is None or 1.0 not in marks:
            rclpy.spin_once(node, timeout_sec=0.05)
            if proc.poll() is not None and 1.0 not in marks:
                break
    finally:
        proc.wait(timeout=120)
        node.destroy_node()
        rclpy.try_shutdown()
    if 0.1 not in marks or 1.0 not in marks:
        raise RuntimeError(f'the graph run did not finish (exit code {proc.returncode})')
    (t0, s0), (t1, s1) = marks[0.1], marks[1.0]
    return (s1 - s0) / (t1 - t0)


def _windowed_mean(path, key, skip):
    import csv
    rows = list(csv.DictReader(open(path)))[skip:]
    return sum(float(r[key]) for r in rows) / max(1, len(rows)), len(rows)


def _learning_config(task, steps, start_steps, hidden, seed, log_every):
    from ..core.config import AgentConfig, RunConfig, TD3Config
    return RunConfig(task=task, steps=steps, seed=seed, start_steps=start_steps, eval_every=0,
                     eval_episodes=0, log_every=log_every, threads=2,
                     agent=AgentConfig(algorithm='dexr', td3=TD3Config(hidden=tuple(hidden))))


def in_process_learning_rate(cfg, out):
    """The runner's windowed env steps/s (one update each) over its learning phase, and the
    number of windows."""
    from ..runners.population import Trainer
    Trainer(cfg, out, progress=False, tensorboard=False).train()
    # train.csv has rows for learning windows only, each log_every steps of its own time.
    return _windowed_mean(out / 'train.csv', 'steps_per_second', 0)


def graph_learning_rate(cfg, out, threads):
    """The same run through the bringup: the learner node's windowed updates/s over its
    learning phase (a learner with `threads` torch threads), and the number of windows."""
    config = out.parent / f'{out.name}.yaml'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': cfg.task, 'algorithm': cfg.agent.algorithm,
                                        'hidden': list(cfg.agent.td3.hidden), 'steps': cfg.steps,
                                        'start_steps': cfg.start_steps, 'seed': cfg.seed,
                                        'eval_every': 0, 'eval_episodes': 0,
                                        'log_every': cfg.log_every, 'threads': threads}}}))
    code = subprocess.call([sys.executable, '-m', 'dexr_ros.bringup', '--config', str(config),
                            '--out', str(out), '--no-progress'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if code != 0:
        raise RuntimeError(f'the bringup exited with {code}')
    # The learner's first window starts at its start-up (warm-up included): skip it.
    return _windowed_mean(out / 'train.csv', 'updates_per_second', 1)


def learning_rates(task, steps, start_steps, hidden, workdir, seed=0, log_every=500,
                   learner_threads=(2,), rounds=1):
    """The same dexr run (task, seed, budget, warm-up, sizes) in-process and through the
    bringup, `rounds` times, the in-process run first in even rounds and last in odd ones (this
    VM's speed drifts within minutes). Returns ({'in-process' or threads: [rate per round]},
    {same keys: windows})."""
    cfg = _learning_config(task, steps, start_steps, hidden, seed, log_every)
    windows, runs = {}, itertools.count()

    def measure(side):
        out = workdir / f'run{next(runs)}-{side}'
        rate, windows[side] = (in_process_learning_rate(cfg, out) if side == 'in-process'
                               else graph_learning_rate(cfg, out, side))
        return rate
    rates = interleaved(measure, ['in-process', *learner_threads], rounds)
    return rates, windows


def _torch_cat_pack(modules, version):
    """The weights packing before this benchmark's fix (torch.cat), for the before/after."""
    from ..core.serialization import WeightsPacket, named_tensors, compute_checksum
    tensors = named_tensors(modules)
    names = tuple(n for n, _ in tensors)
    shapes = tuple(tuple(t.shape) for _, t in tensors)
    data = torch.cat([t.detach().reshape(-1).float() for _, t in tensors]).numpy()
    return WeightsPacket(int(version), names, shapes, data,
                         compute_checksum(version, names, shapes, data))


def pack_times(hidden, threads=2, repeats=50):
    """Median ms of packing dexr's two actors, torch.cat (before) and numpy (now), with the
    learner's torch thread count."""
    torch.set_num_threads(threads)
    actors = make_actors('dexr', 11, 3, np.ones(3, np.float32), tuple(hidden))
    out = {}
    for name, fn in (('torch.cat', _torch_cat_pack), ('numpy', pack)):
        times = []
        for v in range(repeats):
            t0 = time.perf_counter()
            fn(actors, v)
            times.append(1000 * (time.perf_counter() - t0))
        out[name] = statistics.median(times)
    return out


def weights_latency(task, hidden, repeats=20):
    """A policy node process; this process plays sim and learner: publish weights version v,
    then time until the first action that carries v."""
    import rclpy
    from dexr_msgs.msg import Action, Observation, PolicyWeights

    from ..core.tasks import task_spaces
    from ..nodes import qos
    from ..nodes.messages import to_f32, weights_fields
    obs_dim, act_dim, high = task_spaces(task)
    params = Path(tempfile.mkdtemp()) / 'policy.yaml'
    params.write_text(yaml.safe_dump({'/**': {'ros__parameters': {
        'task': task, 'algorithm': 'dexr', 'hidden': hidden, 'start_steps': 0}}}))
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.nodes.policy', '--ros-args',
                             '--params-file', str(params)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('bench_latency')
    obs_pub = node.create_publisher(Observation, 'observation', qos.STEP)
    w_pub = node.create_publisher(PolicyWeights, 'policy_weights', qos.WEIGHTS)
    state = {'step': 0, 'seen': {}}
    actors = make_actors('dexr', obs_dim, act_dim, high, tuple(hidden))

    def send_obs():
        msg = Observation(actor_id=0, episode=0, step=state['step'])
        msg.observation = to_f32(np.zeros(obs_dim))
        obs_pub.publish(msg)

    def on_action(msg):
        state['seen'].setdefault(msg.policy_version, time.perf_counter())
        if msg.step == state['step']:
            state['step'] += 1
            send_obs()

    node.create_subscription(Action, 'action', on_action, qos.STEP)
    latencies, pack_ms = [], []
    try:
        deadline = time.monotonic() + 60
        while not state['seen'] and time.monotonic() < deadline:  # wait for the node
            send_obs()
            rclpy.spin_once(node, timeout_sec=0.2)
        for version in range(1, repeats + 1):
            t0 = time.perf_counter()
            packet = pack(actors, version)
            msg = weights_fields(packet, PolicyWeights(run_id='bench', learner_updates=0))
            pack_ms.append(1000 * (time.perf_counter() - t0))
            t_pub = time.perf_counter()
            w_pub.publish(msg)
            while version not in state['seen']:
                rclpy.spin_once(node, timeout_sec=0.01)
            latencies.append(1000 * (state['seen'][version] - t_pub))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        proc.terminate()
        proc.wait(timeout=30)
    n_floats = msg.data.__len__()
    return latencies, pack_ms, n_floats


def message_costs(hidden, repeats=2000):
    """Mean microseconds of what the learner does per transition besides its update
    (deserialise, check the actor's HMAC tag, check the fields, build + sign + serialise the
    ack), and what signing costs per message kind: an actor's HMAC tag, the learner's Ed25519
    signature of a status and of a weights message of `hidden` (both ends)."""
    from dexr_msgs.msg import LearnerStatus, PolicyWeights, Transition
    from rclpy.serialization import deserialize_message, serialize_message

    from ..security.auth import Keyring, create_run_keys, write_actor_keys
    from ..nodes.messages import check_transition, to_f32, weights_fields
    with tempfile.TemporaryDirectory() as tmp:
        keys = create_run_keys(Path(tmp) / 'keys')
        write_actor_keys(keys, [0])
        learner = Keyring.from_dir(keys, 'learner')
        actor = Keyring.from_dir(keys, 'actor', [0])

    def timed(fn, n=repeats):
        fn()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return 1e6 * (time.perf_counter() - t0) / n

    def status():
        m = LearnerStatus(run_id='bench', transitions_received=1, updates=1, beta=1.0)
        m.actor_ids, m.actor_processed_steps = [0], [5]
        learner.sign(m)
        return m
    t = Transition(actor_id=0, actor_steps=3, reward=1.0)
    t.observation, t.next_observation = to_f32(np.zeros(11)), to_f32(np.zeros(11))
    t.action = to_f32(np.zeros(3))
    actor.sign(t)
    wire, ack = serialize_message(t), status()
    per_transition = {
        'deserialise a Hopper Transition': timed(lambda: deserialize_message(wire, Transition)),
        "check the actor's HMAC tag": timed(lambda: learner.verify(t)),
        'field checks': timed(lambda: check_transition(t, 11, 3)),
        'build and Ed25519-sign the LearnerStatus ack': timed(status),
        'serialise the ack': timed(lambda: serialize_message(ack))}
    weights = weights_fields(pack(make_actors('dexr', 11, 3, np.ones(3, np.float32),
                                              tuple(hidden)), 1), PolicyWeights(run_id='b'))
    learner.sign(weights)
    per_kind = {
        'actor: HMAC-tag a Transition': timed(lambda: actor.sign(t)),
        "sim or policy: verify a LearnerStatus (Ed25519)": timed(lambda: actor.verify(ack)),
        f'learner: sign PolicyWeights ({len(weights.data)} floats)':
            timed(lambda: learner.sign(weights), 50),
        'policy: verify those PolicyWeights': timed(lambda: actor.verify(weights), 50)}
    return per_transition, per_kind


_STATUS_PUBLISHER = """
import sys, time, rclpy
from dexr_msgs.msg import LearnerStatus
from dexr_ros.nodes import qos
rclpy.init()
node = rclpy.create_node('bench_status')
pub = node.create_publisher(LearnerStatus, 'learner_status', qos.STATUS)
rate, n = float(sys.argv[1]), 0
while rclpy.ok():
    n += 1
    pub.publish(LearnerStatus(run_id='bench', transitions_received=n, trained_steps=n,
                              updates=n, updates_per_second=rate, actor_ids=[0],
                              actor_processed_steps=[n]))
    time.sleep(1.0 / rate)
"""


def monitor_cpu(seconds=8.0, rate=100.0):
    """CPU of the bringup's supervisor while a learner publishes one status per transition at
    `rate` Hz (another process): waking per status (before: rclpy.spin_once(node) and a
    progress-bar redraw each time) against polling (now). Returns {mode: (CPU ms per s,
    statuses seen)}."""
    import resource

    from ..security.auth import Keyring
    from ..supervisor.watch import POLL_SECONDS, Monitor

    def cpu():
        r = resource.getrusage(resource.RUSAGE_SELF)
        return r.ru_utime + r.ru_stime

    proc = subprocess.Popen([sys.executable, '-c', _STATUS_PUBLISHER, str(rate)])
    monitor = Monitor(Keyring())
    out = {}
    try:
        deadline = time.monotonic() + 60
        while monitor.status is None and time.monotonic() < deadline:
            time.sleep(0.1)
            monitor.take_pending()
        if monitor.status is None:
            raise RuntimeError('no status from the publisher process in 60 s')

        def wake():
            monitor.rclpy.spin_once(monitor.node, timeout_sec=0.1)

        def poll():
            time.sleep(POLL_SECONDS)
            monitor.take_pending()
        # Polling first: rclpy.spin_once(node) moves the node to the global executor for good.
        for mode, step in (('poll (now)', poll), ('wake per status (before)', wake)):
            seen0, c0, t0 = monitor.handled, cpu(), time.monotonic()
            while time.monotonic() - t0 < seconds:
                step()
                _ = {'updates': monitor.status.updates,
                     'upd/s': f'{monitor.status.updates_per_second:.0f}'}  # the progress line
            elapsed = time.monotonic() - t0
            out[mode] = (1000 * (cpu() - c0) / elapsed, monitor.handled - seen0)
    finally:
        proc.terminate()
        proc.wait(10)
        monitor.close()
    return out


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m dexr_ros.benchmarks.graph',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--task', default='PointMaze-MediumUMaze')
    p.add_argument('--steps', type=int, default=3000)
    p.add_argument('--max-lag', type=int, default=4)
    p.add_argument('--learning', action='store_true',
                   help='compare training speed instead: one dexr run in-process and through '
                   'the graph (same task, seed and budget; Hopper, 6000 steps, 2000 random)')
    p.add_argument('--messages', action='store_true',
                   help="the learner's per-transition message costs (deserialise, HMAC, checks,"
                   ' the ack) and the weights packing, without a graph')
    p.add_argument('--monitor', action='store_true',
                   help="the bringup supervisor's CPU against a learner's 100 status/s: "
                   'waking per status (before) and polling (now)')
    p.add_argument('--learner-threads', type=int, nargs='+', default=[2],
                   help='--learning: the graph once per learner torch thread count (the '
                   'in-process runner uses 2)')
    p.add_argument('--rounds', type=int, default=1,
                   help='--learning: every side this many times, interleaved (the in-process '
                   'run first in even rounds, last in odd ones); the medians compare')
    args = p.parse_args(argv)
    print(f'host: {cpu_description()}', flush=True)   # numbers compare within one host
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_DOMAIN_ID', str(process_domain()))
    hidden = [256, 256]
    if args.messages:
        costs, per_kind = message_costs(hidden)
        for what, us in costs.items():
            print(f'{what:46s} {us:8.1f} us')
        print(f'{"total per transition":46s} {sum(costs.values()):8.1f} us')
        for what, us in per_kind.items():
            print(f'{what:46s} {us:8.1f} us')
        times = pack_times(hidden)
        print(f"weights pack, 2 torch threads: torch.cat {times['torch.cat']:.2f} ms, numpy "
              f"{times['numpy']:.2f} ms ({times['torch.cat'] / times['numpy']:.1f}x)")
        return
    if args.monitor:
        modes = monitor_cpu()
        for mode, (ms, seen) in modes.items():
            print(f'bringup supervisor, {mode:26s} {ms:6.1f} ms CPU per s ({seen} callbacks)')
        (now, _), (before, _) = modes.values()
        print(f'before / now: {before / max(now, 1e-9):.1f}x')
        return
    if args.learning:
        task = 'Hopper' if args.task == 'PointMaze-MediumUMaze' else args.task
        steps = 6000 if args.steps == 3000 else args.steps
        with tempfile.TemporaryDirectory() as tmp:
            rates, windows = learning_rates(task, steps, 2000, hidden, Path(tmp),
                                            learner_threads=args.learner_threads,
                                            rounds=args.rounds)
        print(f'task {task}, dexr + disagreement, (256, 256), seed 0, {steps} steps, 2000 '
              f'random; windowed rates over the learning phase'
              + (f'; median of {args.rounds} interleaved rounds' if args.rounds > 1 else ''))

        def each(side):
            return ('  rounds ' + ' '.join(f'{x:.1f}' for x in rates[side])
                    if args.rounds > 1 else '')
        inproc = statistics.median(rates['in-process'])
        print(f'in-process runner (2 threads): {inproc:7.1f} env steps/s (one update each; '
              f"{windows['in-process']} windows){each('in-process')}")
        for threads in args.learner_threads:
            graph = statistics.median(rates[threads])
            print(f'ROS graph learner ({threads} thread{"s" if threads > 1 else ""}): '
                  f'{graph:7.1f} updates/s ({windows[threads]} windows); graph / in-process: '
                  f'{graph / inproc:.2f}{each(threads)}')
        times = pack_times(hidden)
        print(f"weights pack, 2 torch threads: torch.cat {times['torch.cat']:.2f} ms, numpy "
              f"{times['numpy']:.2f} ms ({times['torch.cat'] / times['numpy']:.1f}x)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        inproc = in_process_steps_per_second(args.task, args.steps, tuple(hidden))
        graph = graph_steps_per_second(args.task, args.steps, hidden, args.max_lag, Path(tmp))
    print(f'task {args.task}, dexr actors (256, 256), no learning, {args.steps} steps')
    print(f'in-process collection:        {inproc:8.0f} env steps/s')
    print(f'ROS graph (lockstep, lag {args.max_lag}):  {graph:8.0f} env steps/s')
    print(f'graph / in-process:           {graph / inproc:8.3f}')
    lat, pack_ms, n = weights_latency(args.task, hidden)
    print(f'weights ({n} floats, {4 * n / 1e6:.2f} MB): pack {statistics.median(pack_ms):.2f} '
          f'ms; publish -> first action using them: median {statistics.median(lat):.2f} ms, '
          f'max {max(lat):.2f} ms over {len(lat)}')


if __name__ == '__main__':
    main()
