"""
The package's layers: imports run one way, and no core module reaches rclpy.

Parsed with ``ast`` from the source, so the test sees every import, deferred ones included:

    contract   suspension_msgs_py (top level) and suspension_msgs_py.bag
    cores      suspension_sim and suspension_control (top level): physics and laws
    ros        suspension_msgs_py.ros: QoS profiles, conversions, the node main()
    nodes      suspension_sim.nodes, suspension_control.nodes, suspension_msgs_py.nodes
    evaluation suspension_sim.evaluation: simulate, scores, analysis, report (no ROS)
    tools      suspension_sim.app: the command line, the graph supervisor, the experiment

A module may import its own layer or a lower one. The physics and the laws know nothing of
each other: the two cores never import one another. And nothing of suspension_msgs_py (its
contract, ros and nodes) imports suspension_sim or suspension_control: the package of the
contract is the lowest, its ros conversions take the cores' record types as arguments and
its nodes (player, recorder) get what they need from their parameters.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('suspension_msgs_py', 'suspension_sim', 'suspension_control')
RANKS = {'contract': 0, 'cores': 1, 'ros': 2, 'nodes': 3, 'evaluation': 4, 'tools': 5}
#: Layers whose modules must not reach rclpy, directly or through another module.
ROS_FREE = ('contract', 'cores', 'evaluation')
#: Optional heavy dependencies: a module built on one may be imported lazily.
HEAVY = ('matplotlib', 'dask', 'distributed', 'pymoo', 'foxglove')
#: The modules that defer project imports: the command line imports each subcommand
#: lazily, so that ``suspension simulate`` starts without rclpy. (Optional heavy
#: dependencies such as matplotlib may be deferred anywhere; they are not checked.)
LAZY_MODULES = {'suspension_sim.app.cli', 'suspension_sim.app.cli_common',
                'suspension_sim.app.graph_cli'}


def layer_of(module: str) -> str:
    parts = module.split('.')
    if parts[0] == 'suspension_msgs_py':
        sub = parts[1] if len(parts) > 2 else ''
        return {'ros': 'ros', 'nodes': 'nodes'}.get(sub, 'contract')
    if len(parts) > 2 and parts[1] in ('nodes', 'evaluation', 'app'):
        return {'nodes': 'nodes', 'evaluation': 'evaluation', 'app': 'tools'}[parts[1]]
    return 'cores'


def module_files() -> dict[str, Path]:
    files = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob('*.py')):
            parts = path.relative_to(ROOT).with_suffix('').parts
            if parts[-1] == '__init__':
                parts = parts[:-1]
            files['.'.join(parts)] = path
    return files


MODULES = module_files()


def imports_of(path: Path) -> list[tuple[str, bool, int]]:
    """List ``(imported module, deferred, line)`` for every import of the file."""
    tree = ast.parse(path.read_text(), str(path))
    found = []

    def visit(node, deferred: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = deferred or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef))
            if isinstance(child, ast.Import):
                found.extend((alias.name, deferred, child.lineno) for alias in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                found.append((child.module, deferred, child.lineno))
                # ``from package import module`` imports the module too.
                found.extend((f'{child.module}.{alias.name}', deferred, child.lineno)
                             for alias in child.names
                             if f'{child.module}.{alias.name}' in MODULES)
            visit(child, inner)

    visit(tree, False)
    return found


def imports_heavy(module: str) -> bool:
    """Return True if ``module`` imports an optional heavy dependency at its top level."""
    return any(not deferred and name.split('.')[0] in HEAVY
               for name, deferred, _ in imports_of(MODULES[module]))


def project_imports(module: str) -> list[tuple[str, bool, int]]:
    return [(name, deferred, line) for name, deferred, line in imports_of(MODULES[module])
            if name in MODULES]


def test_the_layers_cover_every_module():
    assert len(MODULES) > 40
    assert {layer_of(m) for m in MODULES} == set(RANKS)


@pytest.mark.parametrize('module', sorted(MODULES))
def test_imports_run_one_way(module):
    here = layer_of(module)
    for name, _, line in project_imports(module):
        there = layer_of(name)
        assert RANKS[there] <= RANKS[here], (
            f'{MODULES[module].relative_to(ROOT)}:{line}: {module} ({here}) imports {name} '
            f'({there}), a higher layer')
        if here == there == 'cores':
            assert name.split('.')[0] == module.split('.')[0], (
                f'{MODULES[module].relative_to(ROOT)}:{line}: the physics and the laws '
                f'must not import each other ({module} imports {name})')


CONTRACT_PACKAGE = sorted(m for m in MODULES if m.split('.')[0] == 'suspension_msgs_py')


@pytest.mark.parametrize('module', CONTRACT_PACKAGE)
def test_the_contract_package_imports_neither_core(module):
    for name, _, line in project_imports(module):
        assert name.split('.')[0] == 'suspension_msgs_py', (
            f'{MODULES[module].relative_to(ROOT)}:{line}: {module} imports {name}: nothing '
            f'under suspension_msgs_py may import suspension_sim or suspension_control')


@pytest.mark.parametrize('module', sorted(MODULES))
def test_no_import_is_deferred_to_dodge_a_cycle(module):
    if module in LAZY_MODULES:
        return
    for name, deferred, line in imports_of(MODULES[module]):
        if name in MODULES and imports_heavy(name):
            continue    # a project module built on an optional heavy dependency
        assert not (deferred and name.split('.')[0] in PACKAGES + ('rclpy',)), (
            f'{MODULES[module].relative_to(ROOT)}:{line}: {module} defers the import of {name}')


def reaches_rclpy(module: str, seen: set[str] | None = None) -> list[str] | None:
    """Return the import chain from ``module`` to rclpy, or None."""
    seen = set() if seen is None else seen
    seen.add(module)
    for name, _, _ in imports_of(MODULES[module]):
        if name.split('.')[0] == 'rclpy':
            return [module, name]
        if name in MODULES and name not in seen:
            chain = reaches_rclpy(name, seen)
            if chain:
                return [module, *chain]
    return None


@pytest.mark.parametrize('module', sorted(m for m in MODULES if layer_of(m) in ROS_FREE))
def test_core_and_evaluation_modules_never_reach_rclpy(module):
    chain = reaches_rclpy(module)
    assert chain is None, ' -> '.join(chain or [])


def test_the_checks_catch_a_violation(tmp_path):
    bad = tmp_path / 'bad.py'
    bad.write_text('import os\n\n\ndef f():\n    from suspension_sim.app import graph\n'
                   '    import rclpy\n')
    found = imports_of(bad)
    assert ('suspension_sim.app.graph', True, 5) in found and ('rclpy', True, 6) in found
    assert layer_of('suspension_sim.app.graph') == 'tools'
    assert layer_of('suspension_msgs_py.bag.reader') == 'contract'
    assert layer_of('suspension_control.nodes.controller') == 'nodes'
    assert reaches_rclpy('suspension_msgs_py.ros.qos') is not None
    upward = tmp_path / 'upward.py'
    upward.write_text('from suspension_sim.plant import PlantSample\n')
    assert [name for name, _, _ in imports_of(upward) if name in MODULES] == [
        'suspension_sim.plant']
