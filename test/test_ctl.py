"""`python -m dexr_ros.ctl` against a running graph: set, get, describe, refuse, status."""
import subprocess
import sys

import pytest

from dexr_ros.client.ctl import parse_value
from graph_helpers import close_nodes, make_graph

pytestmark = pytest.mark.ros


def test_values_are_read_as_ros2_param_set_reads_them():
    assert parse_value('10000') == 10000 and isinstance(parse_value('10000'), int)
    assert parse_value('1e-3') == '1e-3'        # YAML 1.1: a string, as ros2cli sends it
    assert parse_value('0.5') == 0.5 and parse_value('true') is True
    assert parse_value('[16, 16]') == [16, 16] and parse_value('hello') == 'hello'


@pytest.fixture
def graph(ros_context, executor, tmp_path):
    nodes = make_graph(ros_context, executor, tmp_path / 'run')
    yield nodes
    close_nodes(nodes)


def ctl(spin_until, *args):
    """Run the ctl in its own process while this test's executor serves the graph."""
    proc = subprocess.Popen([sys.executable, '-m', 'dexr_ros.ctl', '--timeout', '20', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        spin_until(lambda: proc.poll() is not None, 60.0, f'ctl {" ".join(args)}')
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, proc.stdout.read(), proc.stderr.read()


def test_set_get_describe_and_refuse_through_the_parameter_services(graph, spin_until):
    learner, policy, _ = graph
    code, out, err = ctl(spin_until, 'param', 'set', '/learner', 'beta', '10000')
    assert code == 0 and 'successful' in out, err
    assert learner.get_parameter('beta').value == 10000.0
    code, out, _ = ctl(spin_until, 'param', 'get', '/learner', 'beta')
    assert code == 0 and out.strip() == 'double value is: 10000.0'
    code, out, _ = ctl(spin_until, 'param', 'set', '/policy', 'truncation_p', '1e-3')
    assert code == 0 and policy.get_parameter('truncation_p').value == 0.001
    # A refusal: the node's reason, a non-zero exit, nothing changed.
    code, out, err = ctl(spin_until, 'param', 'set', '/policy', 'truncation_p', '1.5')
    assert code == 1 and err.startswith('refused:') and 'out of range' in err
    assert policy.get_parameter('truncation_p').value == 0.001
    code, out, _ = ctl(spin_until, 'param', 'describe', '/policy', 'truncation_p')
    assert code == 0 and 'type: double' in out and 'range: [0, 1]' in out
    code, out, _ = ctl(spin_until, 'param', 'list', '/learner')
    assert code == 0 and {'beta', 'algorithm', 'task'} <= set(out.split())
    code, _, err = ctl(spin_until, 'param', 'get', '/learner', 'no_such_param')
    assert code == 1 and "no parameter 'no_such_param'" in err


def test_status_prints_the_learners_report(graph, spin_until):
    code, out, err = ctl(spin_until, 'status', '--once')
    assert code == 0, err
    assert out.startswith('run ') and 'updates' in out and 'beta 1' in out


def test_a_node_that_is_not_there_is_named(ros_domain_id):
    proc = subprocess.run([sys.executable, '-m', 'dexr_ros.ctl', '--timeout', '2', 'param',
                           'get', '/nobody', 'beta'], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1 and 'node /nobody not found' in proc.stderr
