"""Build the three nodes in one process on a test's private context, and talk to them."""
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

TASK = 'PointMaze-MediumUMaze'


def overrides(values):
    return [Parameter(k, value=v) for k, v in values.items()]


SIGNED = 'signed'


def make_graph(context, executor, run_dir, horizon=40, learner_extra=None, policy_extra=None,
               key_dir=SIGNED):
    """learner + sim + policy with tiny nets and short episodes, all on `executor`.

    Signed by default, as a run is (issue 43: a test graph then hears no other run's
    messages): keys of its own beside run_dir, or those in `key_dir`. key_dir=None runs it
    unsigned, for a test of the checks that stand behind the signatures."""
    from dexr_ros.security.auth import create_run_keys, write_actor_keys
    from dexr_ros.nodes.learner import LearnerNode
    from dexr_ros.nodes.policy import PolicyNode
    from dexr_ros.nodes.sim import SimNode
    from pathlib import Path
    common = {'task': TASK, 'seed': 0}
    if key_dir == SIGNED:
        key_dir = write_actor_keys(create_run_keys(Path(run_dir).parent / 'keys'), [0])
    if key_dir is not None:                   # the run's keys: every message signed
        common['key_dir'] = str(key_dir)
    learner = LearnerNode(context=context, parameter_overrides=overrides({
        **common, 'algorithm': 'dexr', 'hidden': [16, 16], 'batch_size': 16, 'steps': 0,
        'start_steps': 20, 'eval_every': 0, 'weights_every': 5, 'log_every': 20,
        'run_dir': str(run_dir), **(learner_extra or {})}))
    policy = PolicyNode(context=context, parameter_overrides=overrides({
        **common, 'algorithm': 'dexr', 'hidden': [16, 16], 'start_steps': 10,
        'truncation_p': 0.1, **(policy_extra or {})}))
    sim = SimNode(context=context, parameter_overrides=overrides({
        **common, 'horizon': horizon, 'max_lag': 2, 'resend_period': 0.5}))
    for node in (learner, policy, sim):
        executor.add_node(node)
    return learner, policy, sim


def set_param(client_node, executor, spin_until, node_name, name, value, ptype=None):
    """Call /<node>/set_parameters (what `ros2 param set` does); returns its result."""
    client = client_node.create_client(SetParameters, f'/{node_name}/set_parameters')
    spin_until(client.service_is_ready, 10.0, f'{node_name}/set_parameters')
    param = Parameter(name, ptype, value) if ptype is not None else Parameter(name, value=value)
    future = client.call_async(SetParameters.Request(parameters=[param.to_parameter_msg()]))
    spin_until(future.done, 10.0, f'answer of {node_name}/set_parameters')
    client_node.destroy_client(client)
    return future.result().results[0]


def close_nodes(nodes):
    """Close (a node's own clean-up, if it has one) and destroy every node."""
    for node in nodes:
        if hasattr(node, 'close'):
            node.close()
        node.destroy_node()


def graph_with_forger(context, executor, run_dir, **graph_kw):
    """A generator for fixtures: the graph plus a 'forger' node recording the actions;
    yields (nodes, forger, actions), then closes everything."""
    import rclpy
    from dexr_msgs.msg import Action
    nodes = make_graph(context, executor, run_dir, **graph_kw)
    forger = rclpy.create_node('forger', context=context)
    executor.add_node(forger)
    actions = []
    forger.create_subscription(Action, 'action', actions.append, 100)
    yield nodes, forger, actions
    close_nodes((*nodes, forger))
