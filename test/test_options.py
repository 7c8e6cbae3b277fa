"""One definition of a run's options (core/options.py): every RunConfig field is a flag of
train and (where the graph has it) of the bringup, each flag reaches the field it names, and the
bringup takes a RunConfig file, a run's own config.yaml included."""
import pytest
import yaml

from dexr_ros.core.config import RunConfig, from_dict, to_dict
from dexr_ros.core.options import (BY_PATH, GRAPH_OPTIONS, OPTIONS, get_path, leaf_paths,
                                   node_params)
from dexr_ros.supervisor import bringup
from dexr_ros.runners import train


def other_value(option):
    """A valid value of the option that differs from its default."""
    default = option.default()
    if option.path == 'task':
        return 'Hopper'
    if option.choices:
        return next(c for c in option.choices if c != default)
    if isinstance(default, tuple):
        return (7, 5)
    if isinstance(default, int):
        return default + 3 if option.high is None or default + 3 <= option.high else default - 1
    low = option.low if option.low is not None else 0.0
    high = option.high if option.high is not None else default + 1.0
    value = (default + high) / 2 if default < high else (default + low) / 2
    return value if value != default else low


def argv_of(options):
    argv = []
    for o in options:
        value = other_value(o)
        argv += [o.flag, *map(str, value)] if isinstance(value, tuple) else [o.flag, str(value)]
    return argv


def flags_of(parser):
    return {s for a in parser._actions for s in a.option_strings}


def test_every_run_config_field_is_one_option_and_a_flag_of_both_commands_or_says_why_not():
    assert sorted(BY_PATH) == sorted(leaf_paths()) and len(BY_PATH) == len(OPTIONS)
    assert len({o.param for o in OPTIONS}) == len(OPTIONS)     # one name, one field
    train_flags, bringup_flags = flags_of(train.build_parser()), flags_of(bringup.build_parser())
    for o in OPTIONS:
        assert o.flag in train_flags, o.path
        assert (o.flag in bringup_flags) == (not o.graph), o.path
        assert o.help
    assert {o.path for o in OPTIONS if o.graph} == {
        'agent.eipo.hidden', 'agent.eipo.num_envs', 'agent.eipo.num_steps'}


def test_each_train_flag_sets_the_field_it_names():
    # --algorithm eipo would refuse the TD3 family's --impl: every other value at once.
    options = [o for o in OPTIONS if o.path != 'agent.algorithm']
    args = train.build_parser().parse_args(argv_of(options))
    cfg = train.config_from_args(args)
    for o in options:
        expected = other_value(o)
        assert get_path(cfg, o.path) == pytest.approx(expected), o.path


def test_each_bringup_flag_reaches_the_node_parameter_of_its_field(tmp_path):
    options = [o for o in GRAPH_OPTIONS if o.path != 'agent.algorithm']
    args = bringup.build_parser().parse_args(argv_of(options) + ['--out', str(tmp_path)])
    params, _, _ = bringup.resolve_params(args)
    for o in options:
        value = other_value(o)
        assert params[o.node][o.param] == (list(value) if isinstance(value, tuple) else value), \
            o.path


def test_a_run_config_file_gives_each_node_its_fields_and_flags_override_it(tmp_path):
    cfg = RunConfig(task='Hopper', steps=1234, seed=3, start_steps=77)
    cfg = from_dict(RunConfig, {**to_dict(cfg), 'agent': {**to_dict(cfg.agent), 'beta': 42.0,
                                                         'int_reward_scale': 0.5}})
    path = tmp_path / 'config.yaml'
    path.write_text(yaml.safe_dump({**to_dict(cfg), 'precision': 'fp32', 'population': 1}))
    args = bringup.build_parser().parse_args(['--config', str(path), '--seed', '9',
                                              '--out', str(tmp_path / 'r')])
    params, _, _ = bringup.resolve_params(args)
    expected = node_params(cfg, 'learner')
    expected['seed'] = 9
    assert {k: params['learner'][k] for k in expected} == expected
    assert params['learner']['precision'] == 'fp32'
    assert {k: params['policy'][k] for k in node_params(cfg, 'policy')} == \
        node_params(cfg, 'policy')
    assert params['policy']['seed'] == params['sim']['seed'] == 9


def test_a_bad_run_config_file_is_refused_with_the_field_named(tmp_path):
    path = tmp_path / 'config.yaml'
    path.write_text(yaml.safe_dump({'task': 'Hopper', 'stepz': 5}))
    args = bringup.build_parser().parse_args(['--config', str(path)])
    with pytest.raises(SystemExit, match='stepz'):
        bringup.resolve_params(args)


def test_flags_default_to_not_given_so_files_and_task_defaults_apply():
    for parser in (train.build_parser(), bringup.build_parser()):
        args = parser.parse_args([])
        assert all(getattr(args, o.dest, None) is None for o in OPTIONS), parser.prog
