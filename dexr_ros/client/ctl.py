"""Parameters and status of a running graph, for installs without ros2cli (pip-only).

    python -m dexr_ros.ctl param list /learner
    python -m dexr_ros.ctl param get /learner beta
    python -m dexr_ros.ctl param set /learner beta 10000
    python -m dexr_ros.ctl param describe /policy truncation_p
    python -m dexr_ros.ctl status [--once]

`param set` reads the value as YAML, as `ros2 param set` does (10000 an integer, 1e-3 a
string, true a bool: the nodes take integers and numeric strings for their doubles), and a
refusal prints the node's reason and exits 1 (ros2cli exits 0 there). The graph is found on
this shell's ROS_DOMAIN_ID and discovery settings, like any ROS 2 tool. Written on rclpy's
parameter client (rclpy.parameter_client), since ros2cli is not on PyPI.
"""
import argparse
import sys
import time

import yaml

TYPE_NAMES = {0: 'not set', 1: 'bool', 2: 'integer', 3: 'double', 4: 'string',
              5: 'byte array', 6: 'bool array', 7: 'integer array', 8: 'double array',
              9: 'string array'}


class CtlError(Exception):
    pass


def parse_value(text):
    """A command-line value as `ros2 param set` reads it: YAML."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return text if value is None or isinstance(value, dict) else value


def _value_text(msg):
    from rclpy.parameter import parameter_value_to_python
    value = parameter_value_to_python(msg)
    return 'not set' if value is None else repr(list(value)) if not isinstance(
        value, (str, int, float, bool)) else str(value)


class Ctl:
    def __init__(self, timeout=5.0):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node(f'dexr_ctl_{int(time.time() * 1e3) % 10**9}',
                                      context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.timeout = timeout

    def close(self):
        self.node.destroy_node()
        self.rclpy.shutdown(context=self.context)

    def _wait(self, future, what):
        deadline = time.monotonic() + self.timeout
        while not future.done():
            if time.monotonic() > deadline:
                raise CtlError(f'no answer from {what} within {self.timeout:g} s')
            self.executor.spin_once(timeout_sec=0.05)
        return future.result()

    def client(self, node_name):
        from rclpy.parameter_client import AsyncParameterClient
        name = node_name if node_name.startswith('/') else '/' + node_name
        client = AsyncParameterClient(self.node, name)
        deadline = time.monotonic() + self.timeout
        while not client.services_are_ready():
            if time.monotonic() > deadline:
                raise CtlError(f'node {name} not found: is the graph running on this '
                               'ROS_DOMAIN_ID, with the same discovery settings?')
            self.executor.spin_once(timeout_sec=0.05)
        return client, name

    def list(self, node_name):
        client, name = self.client(node_name)
        return sorted(self._wait(client.list_parameters(), name).result.names)

    def get(self, node_name, param):
        client, name = self.client(node_name)
        values = self._wait(client.get_parameters([param]), name).values
        if not values or values[0].type == 0:
            raise CtlError(f'{name} has no parameter {param!r}')
        return TYPE_NAMES.get(values[0].type, '?'), _value_text(values[0])

    def describe(self, node_name, param):
        client, name = self.client(node_name)
        descs = self._wait(client.describe_parameters([param]), name).descriptors
        if not descs or descs[0].type == 0:
            raise CtlError(f'{name} has no parameter {param!r}')
        d = descs[0]
        lines = [f'parameter {d.name} of {name}', f'  type: {TYPE_NAMES.get(d.type, "?")}',
                 f'  description: {d.description}', f'  read only: {d.read_only}']
        for r in d.floating_point_range:
            lines.append(f'  range: [{r.from_value:g}, {r.to_value:g}]')
        for r in d.integer_range:
            lines.append(f'  range: [{r.from_value}, {r.to_value}]')
        return '\n'.join(lines)

    def set(self, node_name, param, text):
        from rclpy.parameter import Parameter
        client, name = self.client(node_name)
        value = parse_value(text)
        try:
            p = Parameter(param, value=value)
        except TypeError as e:
            raise CtlError(f'cannot send {text!r} as a parameter value: {e}') from None
        result = self._wait(client.set_parameters([p]), name).results[0]
        return result.successful, result.reason

    def status(self, once=False, interval=1.0):
        """Print the learner's status as it arrives (once: the first, then return)."""
        from diagnostic_msgs.msg import DiagnosticArray
        from dexr_msgs.msg import LearnerStatus

        from ..nodes import qos
        seen, diags = [], {}
        self.node.create_subscription(LearnerStatus, '/learner_status', seen.append,
                                      qos.STATUS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', lambda m: diags.update(
            {st.hardware_id: st for st in m.status}), 50)
        deadline = time.monotonic() + self.timeout
        shown = 0
        while True:
            self.executor.spin_once(timeout_sec=0.1)
            if len(seen) > shown:
                shown = len(seen)
                print(format_status(seen[-1]), flush=True)
                for name, st in sorted(diags.items()):
                    kv = ', '.join(f'{v.key}={v.value}' for v in st.values)
                    print(f'  {name}: {st.message}; {kv}', flush=True)
                if once:
                    return seen[-1]
                deadline = time.monotonic() + max(self.timeout, 10 * interval)
            elif time.monotonic() > deadline:
                raise CtlError('no /learner_status: is the graph running on this '
                               'ROS_DOMAIN_ID?')


def format_status(m):
    actors = ', '.join(f'{a}: {s}' for a, s in zip(m.actor_ids, m.actor_processed_steps))
    return (f'run {m.run_id}{" (done)" if m.done else ""}: {m.updates} updates, '
            f'{m.trained_steps} env steps trained, {m.transitions_received} transitions '
            f'({m.transitions_rejected} refused, {m.transitions_lost} lost), weights '
            f'v{m.weights_version}, beta {m.beta:g}, {m.updates_per_second:.1f} updates/s, '
            f'ext critic loss {m.ext_critic_loss:.4g}; actors {{{actors}}}')


def build_parser():
    p = argparse.ArgumentParser(prog='python -m dexr_ros.ctl',
                                description=__doc__.split('\n\n')[0])
    p.add_argument('--timeout', type=float, default=5.0, help='seconds to wait for an answer')
    sub = p.add_subparsers(dest='cmd', required=True)
    param = sub.add_parser('param', help='list, get, set or describe a node parameter')
    verbs = param.add_subparsers(dest='verb', required=True)
    verbs.add_parser('list').add_argument('node')
    for verb in ('get', 'describe'):
        v = verbs.add_parser(verb)
        v.add_argument('node')
        v.add_argument('name')
    s = verbs.add_parser('set')
    s.add_argument('node')
    s.add_argument('name')
    s.add_argument('value', help='read as YAML, as ros2 param set does')
    st = sub.add_parser('status', help="the learner's status and every node's /diagnostics, "
                        'refreshed as they are published')
    st.add_argument('--once', action='store_true', help='print one status and exit')
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    ctl = Ctl(args.timeout)
    try:
        if args.cmd == 'status':
            ctl.status(once=args.once)
        elif args.verb == 'list':
            print('\n'.join(f'  {n}' for n in ctl.list(args.node)))
        elif args.verb == 'get':
            kind, text = ctl.get(args.node, args.name)
            print(f'{kind} value is: {text}')
        elif args.verb == 'describe':
            print(ctl.describe(args.node, args.name))
        else:
            ok, reason = ctl.set(args.node, args.name, args.value)
            if not ok:
                print(f'refused: {reason}', file=sys.stderr)
                return 1
            print('set parameter successful')
        return 0
    except CtlError as e:
        print(f'error: {e}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        ctl.close()


if __name__ == '__main__':
    sys.exit(main())
