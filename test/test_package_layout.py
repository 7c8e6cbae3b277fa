"""The package's import arrows run one way (docs/architecture.md draws them): no cycles, and no
module imports a layer above its own. Every import counts, those inside functions too."""
import ast
from collections import defaultdict
from pathlib import Path

import dexr_ros

ROOT = Path(dexr_ros.__file__).parent
# Lower imports higher never, and folders of one layer never import each other: core is the
# algorithms, theory the linear-MDP track, records what a run writes (run directories, host
# facts, bags), security the run's keys and signatures, runners train in-process, deployment
# exports a trained policy, reporting reads runs into figures and the evidence page, video
# renders a policy, nodes are the ROS graph's rclpy nodes and their helpers, supervisor the
# bringup that starts and watches them, client the ctl client of a running graph, standin the
# MuJoCo stand-in robot, benchmarks measure, grids run experiments, and the top level holds
# only the commands (python -m dexr_ros.<command>).
LAYERS = {'core': 0, 'theory': 1, 'records': 1, 'security': 1, 'runners': 2, 'deployment': 2,
          'reporting': 2, 'video': 2, 'nodes': 3, 'supervisor': 4, 'client': 4, 'standin': 4,
          'benchmarks': 5, 'grids': 5}
TOP = 6


def module_name(path):
    parts = list(path.relative_to(ROOT.parent).with_suffix('').parts)
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


MODULES = {module_name(p): p for p in ROOT.rglob('*.py')}


def layer(module):
    parts = module.split('.')
    return LAYERS[parts[1]] if len(parts) > 2 or parts[1] in LAYERS else TOP


def imports_of(module):
    """The package's modules that `module` imports (a name imported from a package counts as
    the submodule where one exists)."""
    path = MODULES[module]
    package = module if path.name == '__init__.py' else module.rsplit('.', 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ''
            targets = [f'{target}.{a.name}' if f'{target}.{a.name}' in MODULES else target
                       for a in node.names]
        else:
            continue
        out |= {t for t in targets if t in MODULES and t != module}
    return out


GRAPH = {m: imports_of(m) for m in MODULES}


def test_every_import_of_the_package_names_a_module_that_exists():
    """An import inside a function runs only when called: one left behind by a move (runners'
    `from .bags import` after bags went to records/) passed every other test here."""
    missing = []
    for module, path in MODULES.items():
        package = module if path.name == '__init__.py' else module.rsplit('.', 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or '')
                                                     .startswith('dexr_ros')):
                base = package.split('.')[:len(package.split('.')) - node.level + 1] \
                    if node.level else []
                target = '.'.join(base + ([node.module] if node.module else []))
                if target not in MODULES:
                    missing.append(f'{module}:{node.lineno} from {target}')
                    continue
                for alias in node.names:   # a submodule or a name the module defines
                    sub = f'{target}.{alias.name}'
                    if sub not in MODULES and not _defines(MODULES[target], alias.name):
                        missing.append(f'{module}:{node.lineno} {alias.name} from {target}')
    assert not missing, 'imports of names that do not exist:\n' + '\n'.join(missing)


def _defines(path, name):
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and \
                node.name == name:
            return True
        if isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for t in targets:
                if any(isinstance(n, ast.Name) and n.id == name for n in ast.walk(t)):
                    return True
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            if any((a.asname or a.name).split('.')[0] == name for a in node.names):
                return True
        if isinstance(node, (ast.Try, ast.If)):
            if name in ast.unparse(node):
                return True
    return False


def test_the_package_has_the_layout_the_docs_draw():
    top = sorted(m for m in MODULES if m.count('.') == 1 and m.split('.')[1] not in LAYERS)
    assert top == ['dexr_ros.bringup', 'dexr_ros.ctl', 'dexr_ros.deploy', 'dexr_ros.experiments',
                   'dexr_ros.export', 'dexr_ros.lsvi_compare', 'dexr_ros.render',
                   'dexr_ros.report', 'dexr_ros.train']
    # Every folder has its place in the layers (a new one must be given one).
    assert {m.split('.')[1] for m in MODULES if m.count('.') >= 2} == set(LAYERS)


def test_no_import_goes_against_the_arrows():
    wrong = []
    for m, targets in GRAPH.items():
        for t in targets:
            same_package = m.split('.')[:2] == t.split('.')[:2]
            # A package's __init__ is above nothing; the top-level package only holds commands.
            if t == 'dexr_ros' or same_package:
                continue
            if layer(t) >= layer(m):
                wrong.append(f'{m} -> {t}')
    assert not wrong, 'imports against the arrows:\n' + '\n'.join(sorted(wrong))


def test_no_import_cycles():
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):       # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not cycles, f'import cycles: {cycles}'


def test_the_checker_sees_a_cycle_and_a_wrong_arrow(monkeypatch):
    """The two tests above would pass on an empty graph: show they catch what they guard."""
    fake = defaultdict(set, {'dexr_ros.core.a': {'dexr_ros.core.b'},
                             'dexr_ros.core.b': {'dexr_ros.core.a'},
                             'dexr_ros.core.c': {'dexr_ros.reporting.report'},
                             'dexr_ros.reporting.report': set(),
                             'dexr_ros.grids.grid': {'dexr_ros.benchmarks.peers'},
                             'dexr_ros.benchmarks.peers': set()})
    monkeypatch.setattr(__import__(__name__), 'GRAPH', fake)
    import pytest
    with pytest.raises(AssertionError, match='import cycles'):
        test_no_import_cycles()
    with pytest.raises(AssertionError, match='dexr_ros.core.c -> dexr_ros.reporting.report'):
        test_no_import_goes_against_the_arrows()
    with pytest.raises(AssertionError, match='dexr_ros.grids.grid -> dexr_ros.benchmarks.peers'):
        test_no_import_goes_against_the_arrows()     # sideways: one layer, two folders


def test_the_bringup_finds_its_default_config_from_where_it_now_lives():
    """The move to nodes/ once left `python -m dexr_ros.bringup` (the README's main command)
    looking for dexr_ros/config/default.yaml."""
    from dexr_ros.supervisor.bringup import default_config_path
    path = default_config_path()
    assert path.is_file() and path == ROOT.parent / 'config' / 'default.yaml'


# Underscore names of other libraries this package uses on purpose, each with its reason.
FOREIGN_PRIVATE = {
    'torch._foreach_lerp_', 'torch._foreach_add_', 'torch._foreach_copy_',  # fused optimizer steps
    'torch._dynamo',                       # marking the compiled update's dynamic shapes
    'torch.cpu._is_amx_tile_supported', 'torch.cpu._is_avx512_bf16_supported',  # host facts
    'os._exit',                            # the bringup's last resort after a signal storm
    'Rollout._fields',                     # a namedtuple's public API, underscore by design
    'limit._elapsed_steps',                # gymnasium TimeLimit's counter (resume mid-episode)
    'self.u._get_obs', 'self.u._get_rew',  # MuJoCo envs' own observation and reward
}


def private_uses(source):
    """`x._name` (x not self, cls or super()) and `from m import _name` in a module's code."""
    uses = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr.startswith('_') \
                and not node.attr.startswith('__'):
            v = node.value
            if isinstance(v, ast.Name) and v.id in ('self', 'cls'):
                continue
            if isinstance(v, ast.Call) and getattr(v.func, 'id', None) == 'super':
                continue
            uses.append(ast.unparse(node))
        elif isinstance(node, ast.ImportFrom):
            uses += [f'import {a.name}' for a in node.names
                     if a.name.startswith('_') and not a.name.startswith('__')]
    return uses


def test_no_module_reads_another_ones_private_names():
    """Objects work through each other's public interfaces (issue 40): no module reaches into
    another's underscore attributes or imports its underscore names."""
    bad = {f'{p.relative_to(ROOT.parent)}: {u}' for p in ROOT.rglob('*.py')
           for u in private_uses(p.read_text()) if u not in FOREIGN_PRIVATE}
    assert not bad, sorted(bad)
    # The check sees both kinds.
    assert sorted(private_uses('lrn._per_agent(x)\nfrom .a import _b\nself._c\n')) == [
        'import _b', 'lrn._per_agent']


# Modules above the size of one job, each with its reason (issue 48 item 4: no module over
# about 450 lines; a larger one holds more than its name says).
LONG_MODULES = {}


def test_no_module_holds_more_than_one_job():
    long = {str(p.relative_to(ROOT)): n for p in ROOT.rglob('*.py')
            for n in (len(p.read_text().splitlines()),) if n > 460}
    assert set(long) <= set(LONG_MODULES), {k: v for k, v in long.items()
                                             if k not in LONG_MODULES}
