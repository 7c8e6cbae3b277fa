"""One resolver of a run's configuration (issue 48 item 1): `train --config X`, `bringup --config
X` and a grid cell of X resolve every RunConfig field to the same value, and the bringup has
no defaults of its own beneath its file."""
import yaml

from dexr_ros.core.config import RunConfig, to_dict
from dexr_ros.core.options import BY_PATH, GRAPH_OPTIONS, get_path, leaf_paths, set_path
from dexr_ros.grids import cells
from dexr_ros.supervisor import bringup
from dexr_ros.supervisor.params import config_of_sections
from dexr_ros.runners import train

from test_options import other_value

# Where the grid names a run by a value it fixes (ICM's target, td3's beta), X takes one
# the grid keeps as it is: derl has both actors (the actor remedies on int alone apply).
CHOSEN = {'task': 'Hopper', 'agent.algorithm': 'derl', 'agent.intrinsic.model': 'dynamics'}


def config_x():
    cfg = RunConfig()
    for path in leaf_paths():
        cfg = set_path(cfg, path, CHOSEN.get(path, other_value(BY_PATH[path])))
    return cfg.validate()


def test_train_bringup_and_a_grid_cell_of_one_file_resolve_every_field_alike(tmp_path):
    x = config_x()
    assert all(get_path(x, p) != get_path(RunConfig(), p) for p in leaf_paths())
    path = tmp_path / 'x.yaml'
    path.write_text(yaml.safe_dump({**to_dict(x), 'precision': 'fp32'}))

    by_train = train.config_from_args(train.build_parser().parse_args(['--config', str(path)]))
    params, _, by_bringup = bringup.resolve_params(bringup.build_parser().parse_args(
        ['--config', str(path), '--out', str(tmp_path / 'run')]))
    [spec] = cells.expand_grid({'config': str(path), 'cells': [{}]})
    by_grid = cells.run_config(spec)
    for p in leaf_paths():
        assert get_path(by_train, p) == get_path(x, p), f'train: {p}'
        assert get_path(by_bringup, p) == get_path(x, p), f'bringup: {p}'
        assert get_path(by_grid, p) == get_path(x, p), f'grid: {p}'
    # What the nodes are given says the same run (the graph's options; the rest are eipo's
    # widths and envs, which the on-policy learner takes from its own parameters).
    nodes = config_of_sections(params)
    for o in GRAPH_OPTIONS:
        assert get_path(nodes, o.path) == get_path(x, o.path), f'nodes: {o.path}'


def test_a_params_file_without_a_field_resolves_it_as_train_does(tmp_path):
    """The bringup gave steps 50000 (and its own task, seed, algorithm) where its file was
    silent: now RunConfig's default, as train's, under the task's per-task defaults."""
    path = tmp_path / 'params.yaml'
    path.write_text(yaml.safe_dump({'learner': {'ros__parameters': {'task': 'Hopper'}}}))
    _, _, by_bringup = bringup.resolve_params(bringup.build_parser().parse_args(
        ['--config', str(path), '--out', str(tmp_path / 'run')]))
    by_train = train.config_from_args(train.build_parser().parse_args(['--task', 'Hopper']))
    assert by_bringup == by_train
    assert by_bringup.steps == RunConfig().steps


def test_a_grid_cell_sets_its_fields_on_top_of_the_grids_config_and_keeps_its_names():
    grid = {'config': {'task': 'Hopper', 'steps': 300, 'agent': {'td3': {'lr': 0.002}}},
            'hidden': [8, 8], 'cells': [{'algorithms': ['td3', 'dexr'], 'beta': [10]}]}
    td3, dexr = cells.expand_grid(grid)
    assert (td3.variant, dexr.variant) == ('td3', 'dexr-disagreement-b10')
    for spec in (td3, dexr):
        cfg = cells.run_config(spec)
        assert (cfg.task, cfg.steps, cfg.agent.td3.lr, cfg.agent.td3.hidden) == \
            ('Hopper', 300, 0.002, (8, 8))
        assert cfg.threads == cells.GRID_THREADS       # one job per core, unless told
    assert cells.run_config(dexr).agent.beta == 10.0


def test_the_main_jobs_config_uses_the_remedy_and_two_flags_give_the_papers_update(tmp_path):
    """config/default.yaml takes issue 46's winner (it solved Medium-UMaze at beta 10000 where
    TD3's own update did not); RunConfig's default stays TD3's own update, and the flags
    README names turn the remedy off."""
    from dexr_ros.core.config import ActorLossConfig
    assert RunConfig().agent.actor == ActorLossConfig()
    _, _, main_job = bringup.resolve_params(bringup.build_parser().parse_args(
        ['--out', str(tmp_path / 'a')]))
    assert main_job.agent.actor == ActorLossConfig(preact_penalty=0.01, q_term='normalised')
    _, _, paper = bringup.resolve_params(bringup.build_parser().parse_args(
        ['--out', str(tmp_path / 'b'), '--actor-q-term', 'plain', '--actor-preact-penalty', '0']))
    assert paper.agent.actor == ActorLossConfig()
