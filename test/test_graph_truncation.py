"""Through the graph, DEXR's p follows the run's env steps (learner's count), whatever the
episodes' lengths, and a restarted policy node continues the schedule (issue 25)."""
import csv

import pytest
import rclpy
from dexr_msgs.msg import Action

from dexr_ros.core.config import TruncationConfig
from dexr_ros.core.replay import PHASE_INT
from dexr_ros.core.truncation import TruncationSchedule
from dexr_ros.records.runio import load_arrays
from graph_helpers import close_nodes, make_graph

pytestmark = pytest.mark.ros

STEPS, WARM_UP = 300, 40
SCHEDULE = {'truncation_p': 0.1, 'truncation_p_final': 0.01,
            'truncation_decay_start': WARM_UP, 'truncation_decay_steps': STEPS - WARM_UP}
EXPECTED = TruncationSchedule(TruncationConfig(**SCHEDULE))
# The policy counts the run's steps from the learner's last status plus its own actions since;
# lockstep keeps the learner at most max_lag (2) steps behind, and resent observations
# answered twice may add one.
SLACK = 4


def graph(ros_context, executor, tmp_path, horizon, **policy):
    nodes = make_graph(ros_context, executor, tmp_path / 'run', horizon=horizon,
                       learner_extra={'steps': STEPS, 'start_steps': WARM_UP,
                                      'weights_every': 50, 'log_every': 50},
                       policy_extra={**SCHEDULE, **policy})
    probe = rclpy.create_node('probe', context=ros_context)
    executor.add_node(probe)
    actions = []
    probe.create_subscription(Action, 'action', actions.append, 1000)
    return nodes, probe, actions


def first_answers(actions):
    """One action per (episode, step), in the order acted: a re-sent observation's second
    answer is left out."""
    seen, out = set(), []
    for a in actions:
        if (a.episode, a.step) not in seen:
            seen.add((a.episode, a.step))
            out.append(a)
    return out


@pytest.mark.parametrize('horizon', [20, 150])
def test_p_follows_the_runs_steps_for_short_and_long_episodes(ros_context, executor,
                                                              spin_until, tmp_path, horizon):
    nodes, probe, actions = graph(ros_context, executor, tmp_path, horizon)
    learner = nodes[0]
    try:
        spin_until(lambda: learner.done, 120.0, f'the budget of {STEPS} steps')
    finally:
        close_nodes((*nodes, probe))
    acted = first_answers(actions)[:STEPS]
    assert len(acted) == STEPS
    for t, a in enumerate(acted):                # the t-th step of the run (from 0)
        assert EXPECTED.p_at(t) <= a.truncation_p * (1 + 1e-6)
        assert a.truncation_p <= EXPECTED.p_at(t - SLACK) * (1 + 1e-6), t
    middle = WARM_UP + (STEPS - WARM_UP) // 2
    assert acted[middle].truncation_p == pytest.approx(0.1 * 0.1 ** 0.5, rel=0.05)
    assert min(a.truncation_p for a in acted) > 0.01   # the floor only at the budget's end
    # The learner's episodes.csv records it too, and train.csv int's share per window.
    episodes = list(csv.DictReader(open(tmp_path / 'run' / 'episodes.csv')))
    assert {int(e['length']) for e in episodes} == {horizon}
    for e in episodes:
        t = int(e['env_steps']) - 1
        assert EXPECTED.p_at(t) <= float(e['truncation_p']) * (1 + 1e-6) <= \
            EXPECTED.p_at(t - SLACK) * (1 + 1e-5)
    # Each window's int share is the share of int's transitions the learner took in it (their
    # phases, kept in replay.npz), and the episodes' int steps (length less ext's prefix) are
    # those transitions too (one actor: the logged episodes are the run's first steps; the
    # last one's report may come after the learner stopped).
    phase = load_arrays(tmp_path / 'run' / 'replay.npz')['phase']
    assert len(phase) == STEPS
    is_int = phase == PHASE_INT
    start = 0
    rows = list(csv.DictReader(open(tmp_path / 'run' / 'train.csv')))
    assert rows
    for row in rows:
        end = int(row['env_steps'])
        assert float(row['int_share']) == pytest.approx(is_int[start:end].mean()), end
        start = end
    logged = sum(int(e['length']) for e in episodes)
    assert sum(int(e['length']) - int(e['ext_steps']) for e in episodes) == \
        is_int[:logged].sum() > 0


def test_a_restarted_policy_continues_the_schedule(ros_context, executor, spin_until,
                                                   tmp_path):
    from dexr_ros.nodes.policy import PolicyNode
    from graph_helpers import overrides
    state = tmp_path / 'policy_state.json'
    nodes, probe, actions = graph(ros_context, executor, tmp_path, 20, state_file=str(state))
    learner, policy, sim = nodes
    try:
        spin_until(lambda: learner.received >= 150, 60.0, '150 steps')
        policy.close()                             # what a stop or a crash's last save leaves
        executor.remove_node(policy)
        policy.destroy_node()
        run_step = learner.received
        # The bringup restarts a dead policy with resume:=true: it reads its state file...
        again = PolicyNode(context=ros_context, parameter_overrides=overrides({
            'task': 'PointMaze-MediumUMaze', 'seed': 0, 'algorithm': 'dexr',
            'hidden': [16, 16], 'start_steps': 10, **SCHEDULE, 'state_file': str(state),
            'resume': True}))
        assert again.policy.schedule.p == pytest.approx(EXPECTED.p_at(again.policy.schedule.step))
        assert again.policy.schedule.step >= 130 and again.policy.schedule.p < 0.05
        # ...and, had it none, the learner's status says where the run is.
        fresh = PolicyNode(context=ros_context, parameter_overrides=overrides({
            'task': 'PointMaze-MediumUMaze', 'seed': 0, 'algorithm': 'dexr',
            'hidden': [16, 16], 'start_steps': 10, **SCHEDULE, 'actor_id': 1}))
        executor.add_node(fresh)
        spin_until(lambda: fresh.status_mark is not None, 20.0, 'a learner status')
        fresh.policy.schedule.advance(fresh.run_steps())
        assert fresh.policy.schedule.step >= run_step
        assert fresh.policy.schedule.p == pytest.approx(EXPECTED.p_at(fresh.policy.schedule.step))
        close_nodes((again, fresh))
    finally:
        close_nodes((learner, sim, probe))
