"""The bringup's children: one process per node, started with its params file in its own
session, restarted, interrupted and stopped in order (actors, learner, recorder)."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

from ..core.config import ON_POLICY
from .params import NODES

# Every node of the graph by its module (the robot stand-in lives in standin/).
NODE_MODULES = {**{name: f'dexr_ros.nodes.{name}' for name in NODES},
                'robot': 'dexr_ros.standin.robot'}
GLOBAL_TOPICS = {'sim': ('transition', 'episode', 'learner_status'),
                 'policy': ('policy_weights',)}


PR_SET_PDEATHSIG = 1
STOP_SIGNALS = {signal.SIGINT: 0, signal.SIGTERM: 0, signal.SIGHUP: 128 + signal.SIGHUP}


def _die_with_parent(parent_pid):
    """preexec_fn: the child gets SIGINT (a clean stop: the learner writes its checkpoint)
    when the bringup dies, even by SIGKILL, so no node is ever left training on its own."""
    def preexec():
        try:
            import ctypes
            ctypes.CDLL('libc.so.6', use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGINT)
        except (OSError, AttributeError):
            pass                      # not Linux: the bringup's own stop still applies
        if os.getppid() != parent_pid:
            os._exit(1)               # the bringup died before prctl took effect
    return preexec


class Child:
    def __init__(self, name, cmd, log_path, env):
        self.name, self.cmd, self.env = name, cmd, env
        self.log_path = log_path
        self.restarts = 0
        self.held = False        # dead, its restart waiting for a link to come back
        self.log = open(log_path, 'w')
        self._start()

    def _start(self):
        # Own session: the terminal's Ctrl-C reaches the bringup only, which stops children
        # in order (actors before the learner).
        self.proc = subprocess.Popen(self.cmd, stdout=self.log, stderr=subprocess.STDOUT,
                                     env=self.env, start_new_session=True,
                                     preexec_fn=_die_with_parent(os.getpid()))

    def restart(self, extra_args=()):
        """Start the same node again (its log goes on in the same file)."""
        self.restarts += 1
        self.log.write(f'\n[bringup] restart {self.restarts}\n')
        self.log.flush()
        self.cmd = self.cmd + [a for a in extra_args if a not in self.cmd]
        self._start()

    def alive(self):
        return self.proc.poll() is None

    def interrupt(self):
        if self.alive():
            self.proc.send_signal(signal.SIGINT)

    def wait(self, timeout):
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(timeout=10)
        self.log.close()

    def tail(self, lines=15):
        try:
            return ''.join(open(self.log_path).readlines()[-lines:])
        except OSError:
            return ''


def write_params_file(path, params):
    # '/**' matches the node whatever its namespace.
    with open(path, 'w') as f:
        yaml.safe_dump({'/**': {'ros__parameters': params}}, f, sort_keys=False)


def start_children(params, out, actors, role='all', first_actor=0, record=None, world='sim'):
    """record: (bag directory, topics) to start a recorder first, or None. world 'robot': a
    stand-in robot and the robot adapter per actor, in the sim's place."""
    (out / 'params').mkdir(parents=True, exist_ok=True)
    (out / 'logs').mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    children = []
    if record is not None:
        bag, topics = record
        pfile = out / 'params' / 'recorder.yaml'
        write_params_file(pfile, {'bag_dir': str(bag), 'topics': topics})
        children.append(Child('recorder', [sys.executable, '-m', 'dexr_ros.nodes.recorder',
                                           '--ros-args', '--params-file', str(pfile)],
                              out / 'logs' / 'recorder.log', env))
        # Subscribed before anyone publishes, so the bag's counts are the learner's.
        deadline = time.monotonic() + 60
        while not (Path(bag) / 'metadata.yaml').is_file() and time.monotonic() < deadline:
            if not children[0].alive():
                raise SystemExit(f'error: the recorder exited; see {out / "logs"}/recorder.log')
            time.sleep(0.1)
        time.sleep(1.0)       # DDS discovery of its subscriptions

    def launch(kind, label, node_params, namespace):
        pfile = out / 'params' / f'{label}.yaml'
        write_params_file(pfile, node_params)
        module = NODE_MODULES[kind]
        if kind in ('learner', 'policy') and node_params.get('algorithm') in ON_POLICY:
            module = f'dexr_ros.nodes.onpolicy_{kind}'
        if kind == 'sim' and world == 'robot':
            module = 'dexr_ros.nodes.robot_adapter'
        cmd = [sys.executable, '-m', module, '--ros-args', '--params-file',
               str(pfile)]
        if namespace:
            cmd += ['-r', f'__ns:={namespace}']
        for topic in GLOBAL_TOPICS.get(kind, ()):
            cmd += ['-r', f'{topic}:=/{topic}']
        children.append(Child(label, cmd, out / 'logs' / f'{label}.log', env))

    if role in ('all', 'learner'):
        launch('learner', 'learner', params['learner'], None)
    if role == 'learner':
        return children
    # Actors on other hosts may exist too: a host of --role actors always namespaces its own.
    named = actors > 1 or role == 'actors'
    for i in range(first_actor, first_actor + actors):
        ns = f'/actor_{i}' if named else None
        suffix = f'_{i}' if named else ''
        if world == 'robot':      # resets only when the adapter asks: episodes are its own
            launch('robot', 'robot' + suffix, {
                **params['robot'], 'task': params['sim']['task'],
                'seed': params['sim']['seed'] + 1000 * i, 'lockstep': True,
                'episodes': 'external'}, ns)
        for kind in ('sim', 'policy'):
            node_params = dict(params[kind], actor_id=i)
            if kind == 'policy':   # its schedule's decay survives restarts and --resume
                node_params.setdefault('state_file', str(out / f'policy{suffix}_state.json'))
            launch(kind, kind + suffix, node_params, ns)
    return children


def stop_children(children):
    """The actors, then the learner (its checkpoint), then the recorder, which takes in what
    they sent last before it closes the bag."""
    actors = [c for c in children if c.name not in ('learner', 'recorder')]
    learner = [c for c in children if c.name == 'learner']
    recorder = [c for c in children if c.name == 'recorder']
    for group, timeout in ((actors, 15), (learner, 60), (recorder, 15)):
        for c in group:
            c.interrupt()
        for c in group:
            c.wait(timeout)
