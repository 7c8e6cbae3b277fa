"""A runtime change survives a respawn whenever it happened (issue 48 item 3): `ctl param set`
of the learner's beta and of the policy's truncation_p, then kill -9 of that node right after
(no checkpoint since); the respawned node trains with the value set, `ctl param get` and
`ctl status` tell it, and runtime.jsonl records each change with its env step."""
import json

import pytest
import yaml

from test_bringup import processes_mentioning
from test_ctl import ctl
from test_faults import kill_and_wait, watched_bringup

pytestmark = [pytest.mark.ros, pytest.mark.slow]
STEPS = 4000


def test_values_set_at_runtime_survive_a_kill_9_and_the_parameters_tell_them(
        tmp_path, ros_context, executor, spin_until):
    config, out = tmp_path / 'config.yaml', tmp_path / 'run'
    config.write_text(yaml.safe_dump({
        'learner': {'ros__parameters': {'task': 'PointMaze-MediumUMaze', 'hidden': [16, 16],
                                        'intrinsic_hidden': [16, 16], 'batch_size': 16,
                                        'steps': STEPS, 'start_steps': 100, 'eval_every': 0,
                                        # no checkpoint between the set and the kill
                                        'checkpoint_every': 100000, 'weights_every': 20,
                                        'log_every': 50, 'threads': 1}},
        'sim': {'ros__parameters': {'horizon': 60, 'max_lag': 2}}}))
    proc, statuses = watched_bringup(ros_context, executor, config, out)

    try:
        spin_until(lambda: statuses and statuses[-1].updates > 200, 180.0, '200 updates')
        code, _, err = ctl(spin_until, 'param', 'set', '/learner', 'beta', '1000')
        assert code == 0, err
        kill_and_wait('dexr_ros.nodes.learner', out, spin_until)
        restarted = len(statuses)
        spin_until(lambda: len(statuses) > restarted + 2 and statuses[-1].updates > 0, 120.0,
                   'the respawned learner')
        assert statuses[-1].beta == 1000.0
        code, got, err = ctl(spin_until, 'param', 'get', '/learner', 'beta')
        assert code == 0 and got.strip() == 'double value is: 1000.0', err
        code, status, err = ctl(spin_until, 'status', '--once')
        assert code == 0 and 'beta 1000' in status, err

        code, _, err = ctl(spin_until, 'param', 'set', '/policy', 'truncation_p', '0.05')
        assert code == 0, err
        kill_and_wait('dexr_ros.nodes.policy', out, spin_until)
        code, got, err = ctl(spin_until, 'param', 'get', '/policy', 'truncation_p')
        assert code == 0 and got.strip() == 'double value is: 0.05', err
        state = json.loads((out / 'policy_state.json').read_text())
        assert state['schedule']['config']['truncation_p'] == 0.05
        spin_until(lambda: proc.poll() is not None, 300.0, 'the run to finish')
    finally:
        if proc.poll() is None:
            proc.kill()
    output = proc.stdout.read()
    assert proc.returncode == 0, output[-4000:]
    changes = [json.loads(line) for line in (out / 'runtime.jsonl').read_text().splitlines()]
    assert [(c['node'], c['values']) for c in changes] == [
        ('/learner', {'beta': 1000.0}), ('/policy', {'truncation_p': 0.05})]
    assert 200 < changes[0]['env_step'] <= changes[1]['env_step'] < STEPS
    # config.yaml is what the run started with; the log says what changed, and from when
    assert yaml.safe_load((out / 'config.yaml').read_text())['agent']['beta'] == 1.0
    assert not processes_mentioning(str(out))
