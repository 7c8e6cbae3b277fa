"""A run's configuration as the graph's node parameters, through the one resolver.

The bringup takes a RunConfig file (train's --config, a run's own config.yaml) or a ROS params
file with a section per node (config/default.yaml, a run's params/resolved.yaml). Either way
its run options become RunConfig values, the flags go on top, and core/resolve.py resolves the
run exactly as `train` would; each node's section is then that RunConfig's share
(core/options.node_params), beside the node's own settings (max_lag, weights_every, ...) that
are no RunConfig field. No default of its own lives here.
"""
import math
import sys
from pathlib import Path

import yaml

from ..core.config import ON_POLICY, TRUNCATION_FIELDS, from_dict, RunConfig, to_dict
from ..core.options import GRAPH_OPTIONS, flags_given, node_options, node_params, set_path
from ..core.resolve import resolve_run, split_record

NODES = ('learner', 'sim', 'policy', 'robot')
# What only the TD3 family has: the on-policy learner and policy nodes take none of it.
OFF_POLICY_ONLY = {'learner': ('start_steps', 'batch_size', 'weights_every'),
                   'policy': (*TRUNCATION_FIELDS, 'start_steps', 'expl_noise')}


# The learner's actor options that shape the actors a policy node acts with (issue 46's
# LayerNorm trunk, and the actors it is on).
POLICY_ACTOR_SHAPE = ('actor_trunk', 'actor_remedy_on')
# Run options the bringup writes into other nodes' sections than their owner's: read from the
# owner's, the copies given again from the resolved run. (The policy's own start_steps, its
# share of the warm-up, is a setting of its own.)
COPIES = {'learner': tuple(o.param for o in node_options('policy')),
          'sim': ('task', 'seed'), 'robot': ('task', 'seed'),
          'policy': ('task', 'seed', 'algorithm', 'hidden', *POLICY_ACTOR_SHAPE)}


class ConfigError(ValueError):
    pass


def read_config(path):
    """(RunConfig values, {node: its own settings}, record) of a config file of either form."""
    try:
        raw = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f'cannot read config {path}: {e}') from None
    if not isinstance(raw, dict):
        raise ConfigError(f'{path} does not hold a mapping')
    if raw and not set(raw) & set(NODES):
        values, record = split_record(raw, path)
        extras = {name: {} for name in NODES}
        extras['learner'].update({k: record[k] for k in ('precision', 'weights_every')
                                  if k in record})
        return values, extras, record
    unknown = sorted(set(raw) - set(NODES))
    if unknown:
        raise ConfigError(f'{path}: unknown node sections {unknown}; expected {sorted(NODES)}')
    sections = {name: dict(((raw.get(name) or {}).get('ros__parameters') or {}))
                for name in NODES}
    return (*values_of_sections(sections), {})


def values_of_sections(sections):
    """(RunConfig values, the rest of each section) of a params file's node sections: each run
    option read from the section of the node that owns it. Copies elsewhere (the learner
    records the policy's options, the actors repeat task and seed) are the bringup's own
    output and are given again from the resolved run."""
    cfg, given = RunConfig(), []
    options = {o.param: o for o in GRAPH_OPTIONS}
    eipo = sections['learner'].get('algorithm') in ON_POLICY
    for o in GRAPH_OPTIONS:
        if o.param in sections[o.node]:
            path = o.path
            if eipo and path == 'agent.td3.hidden':
                path = 'agent.eipo.hidden'       # the on-policy learner's widths are eipo's
            cfg = set_path(cfg, path, sections[o.node][o.param])
            given.append(path)
    if eipo and 'rollout_steps' in sections['learner']:
        cfg = set_path(cfg, 'agent.eipo.num_steps', sections['learner']['rollout_steps'])
        given.append('agent.eipo.num_steps')
    extras = {name: {k: v for k, v in section.items() if k not in COPIES[name]
                     and not (k in options and options[k].node == name)}
              for name, section in sections.items()}
    extras['learner'].pop('rollout_steps', None)
    return only_given(to_dict(cfg), given), extras


def only_given(plain, paths):
    """The nested mapping of `plain` restricted to the dotted paths given."""
    out = {}
    for path in paths:
        *heads, leaf = path.split('.')
        src, dst = plain, out
        for h in heads:
            src, dst = src[h], dst.setdefault(h, {})
        dst[leaf] = src[leaf]
    return out


def graph_flags(args, eipo):
    """{path: value} of the bringup's run flags (--hidden is eipo's widths for eipo)."""
    flags = flags_given(args, graph=True)
    if eipo and 'agent.td3.hidden' in flags:
        flags['agent.eipo.hidden'] = flags.pop('agent.td3.hidden')
    return flags


def resolve_graph(config_path, args):
    """(RunConfig, per-node parameter sections) of a bringup: the file, the flags, the one
    resolver; then each node's share of the run and its own settings."""
    values, extras, record = read_config(config_path)
    algorithm = (args.algorithm or values.get('agent', {}).get('algorithm')
                 or RunConfig().agent.algorithm)
    flags = graph_flags(args, algorithm in ON_POLICY)
    try:
        from_dict(RunConfig, values)        # the file's own mistakes, named with the file
    except (TypeError, ValueError) as e:
        raise ConfigError(f'{config_path}: {e}') from None
    try:
        cfg = resolve_run(values, flags)
    except (TypeError, ValueError) as e:
        raise ConfigError(str(e)) from None
    if record.get('device', 'cpu') != 'cpu':
        print(f"[bringup] note: {config_path} trained on {record['device']}; the learner node "
              'trains on the CPU', file=sys.stderr)
    given = set(flags) | set(flat_paths(values))
    return cfg, node_sections(cfg, extras, args.actors, given)


def flat_paths(values, prefix=''):
    for k, v in values.items():
        if isinstance(v, dict):
            yield from flat_paths(v, f'{prefix}{k}.')
        else:
            yield prefix + k


def node_sections(cfg, extras, actors, given=()):
    """Each node's parameters for the run `cfg`: its run options and its own settings."""
    params = {name: dict(extras.get(name, {})) for name in NODES}
    learner, policy = params['learner'], params['policy']
    learner.update(node_params(cfg, 'learner'))
    policy.update(node_params(cfg, 'policy'))
    if cfg.agent.algorithm in ON_POLICY:
        _on_policy(cfg, params, given)
    else:
        # The warm-up is counted over all actors; each policy takes its share (unless set).
        policy.setdefault('start_steps', int(math.ceil(cfg.start_steps / actors)))
        policy.update({k: learner[k] for k in POLICY_ACTOR_SHAPE})
    # What the actors must agree on with the learner.
    for name in ('sim', 'policy'):
        params[name].update(task=cfg.task, seed=cfg.seed)
    policy['algorithm'] = cfg.agent.algorithm
    policy['hidden'] = learner['hidden']
    # The learner records the policy's run options in config.yaml (it does not act on them).
    learner.update({o.param: policy[o.param] for o in node_options('policy')
                    if o.param in policy})
    return params


def _on_policy(cfg, params, given):
    """EIPO: the on-policy learner's widths and rollout are eipo's; what only the TD3 family
    has is not given, with one line naming what the user set of it."""
    learner, policy = params['learner'], params['policy']
    learner.update(hidden=list(cfg.agent.eipo.hidden), rollout_steps=cfg.agent.eipo.num_steps)
    by_param = {o.param: o.path for o in GRAPH_OPTIONS}
    dropped = []
    for name, keys in OFF_POLICY_ONLY.items():
        for k in keys:
            if k in params[name] and (by_param.get(k) in given or k not in by_param):
                dropped.append(f'{name}.{k}')
            params[name].pop(k, None)
    if dropped:
        print(f'[bringup] note: eipo has no warm-up, replay batch, collection noise or '
              f'truncation schedule; ignoring {", ".join(dropped)}',
              file=sys.stderr)
    policy['rollout_steps'] = learner['rollout_steps']


def config_of_sections(params):
    """The RunConfig the graph's nodes train with, read back from their sections (what the
    learner node builds from its parameters): for tests and checks."""
    sections = {name: dict(params[name]) for name in NODES}
    values, _ = values_of_sections(sections)
    return from_dict(RunConfig, values)


__all__ = ['ConfigError', 'read_config', 'resolve_graph', 'node_sections',
           'config_of_sections', 'NODES']
