"""A sim node written only against docs/protocol.md trains with our learner and policy."""
import ast
from pathlib import Path

import pytest

from dexr_ros.security.auth import create_run_keys, write_actor_keys
from example_sim_node import ExampleSim
from graph_helpers import close_nodes, overrides

pytestmark = pytest.mark.ros


def test_the_example_imports_nothing_from_the_core():
    tree = ast.parse((Path(__file__).parent / 'example_sim_node.py').read_text())
    modules = [n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)] + \
        [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
    assert not [m for m in modules if m and m.startswith('dexr_ros.core')]


def test_learner_and_policy_train_through_the_example_sim(ros_context, executor, spin_until,
                                                          tmp_path):
    from dexr_ros.nodes.learner import LearnerNode
    from dexr_ros.nodes.policy import PolicyNode
    keys = str(write_actor_keys(create_run_keys(tmp_path / 'keys'), [0]))
    common = {'task': 'gym:Pendulum-v1', 'seed': 0, 'key_dir': keys}
    learner = LearnerNode(context=ros_context, parameter_overrides=overrides({
        **common, 'hidden': [16, 16], 'batch_size': 16, 'steps': 500, 'start_steps': 100,
        'eval_every': 0, 'weights_every': 10, 'log_every': 50, 'run_dir': str(tmp_path / 'r')}))
    policy = PolicyNode(context=ros_context, parameter_overrides=overrides({
        **common, 'hidden': [16, 16], 'start_steps': 50, 'truncation_p': 0.05}))
    sim = ExampleSim(key_dir=keys, context=ros_context)
    nodes = (learner, policy, sim)
    for n in nodes:
        executor.add_node(n)
    try:
        spin_until(lambda: learner.done, 180.0, 'the 500-step budget')
        assert learner.learner.updates == 400 and learner.lost == 0
        assert learner.reject.total == 0 and sim.refused == 0 and policy.reject.total == 0
        assert policy.version >= 30                  # weights flowed back to the acting side
        assert sim.episode == 2                      # Pendulum's own 200-step episodes
    finally:
        close_nodes(nodes)
