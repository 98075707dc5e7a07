"""The import rule of the package (docs/architecture.md, "Layout"): core <- contract <- bag
(the file format) <- runs (runs read back), analyze <- nodes (the recorder and player too) <-
hfd_sim; the contract imports the standard library only. Checked on the source (every
``import``, also those inside functions), not by importing it: a lazy import up a layer is as
much a dependency as one at the top."""
import ast
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'hfd_control'
#: module prefix -> the layers (first two name components) its imports may reach
ALLOWED = {
    'hfd_control.core': {'hfd_control.core'},
    'hfd_control.contract': {'hfd_control.contract'},
    'hfd_control.bag': {'hfd_control.core', 'hfd_control.contract', 'hfd_control.bag'},
    'hfd_control.runs': {'hfd_control.core', 'hfd_control.contract', 'hfd_control.bag',
                         'hfd_control.runs'},
    'hfd_control.plant_kinds': {'hfd_control.core', 'hfd_control.contract', 'hfd_control.bag',
                                'hfd_control.runs'},
    'hfd_control.analyze': {'hfd_control.core', 'hfd_control.contract', 'hfd_control.bag',
                            'hfd_control.runs', 'hfd_control.plant_kinds'},
    'hfd_control.cia402': {'hfd_control.core', 'hfd_control.cia402'},
}


def _modules():
    for path in sorted(PACKAGE.rglob('*.py')):
        parts = path.relative_to(ROOT).with_suffix('').parts
        is_pkg = parts[-1] == '__init__'
        yield '.'.join(parts[:-1] if is_pkg else parts), is_pkg, path


def _imports(name: str, is_pkg: bool, path: pathlib.Path):
    """Absolute names of everything ``path`` imports (``from a import b`` gives a and a.b)."""
    package = name if is_pkg else name.rpartition('.')[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split('.')[:len(package.split('.')) - node.level + 1]
                module = '.'.join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            yield module
            yield from (f'{module}.{alias.name}' for alias in node.names)


def _layer(module: str) -> str:
    return '.'.join(module.split('.')[:2])


def test_the_scan_sees_imports():
    # the scan itself: the known downward imports must be found, or the tests below prove nothing
    found = {name: set(_imports(name, is_pkg, path)) for name, is_pkg, path in _modules()}
    assert 'hfd_control.contract' in found['hfd_control.nodes.messages']
    assert 'hfd_control.contract.topics' in found['hfd_control.contract.codec']
    assert 'struct' in found['hfd_control.contract.codec']
    assert 'hfd_control.core.errors' in found['hfd_control.bag.errors']
    assert 'hfd_control.core.simulation' in found['hfd_control.runs.feed_drive']  # in a function
    assert 'hfd_control.core.errors' in found['hfd_control.core.scenario']  # relative import


def test_no_module_of_hfd_control_imports_hfd_sim():
    bad = [(name, m) for name, is_pkg, path in _modules() for m in _imports(name, is_pkg, path)
           if m.split('.')[0] == 'hfd_sim']
    assert not bad, f'hfd_control must not import hfd_sim (it runs hfd_control): {bad}'


@pytest.mark.parametrize('prefix', sorted(ALLOWED))
def test_layer_imports_only_from_below(prefix):
    bad = []
    for name, is_pkg, path in _modules():
        if not (name == prefix or name.startswith(prefix + '.')):
            continue
        for m in _imports(name, is_pkg, path):
            if m.split('.')[0] in ('hfd_control', 'hfd_sim') and m != 'hfd_control' \
                    and _layer(m) not in ALLOWED[prefix]:
                bad.append((name, m))
    allowed = sorted(ALLOWED[prefix]) or 'the standard library and third-party packages'
    assert not bad, f'{prefix} may import only {allowed} of this project, found {bad}'


def test_the_contract_imports_the_standard_library_only():
    # not even numpy: the contract (topics, codecs, stamp rules) is what a bag is read with on a
    # machine without ROS, and what a foreign node is written against
    contract = [(name, is_pkg, path) for name, is_pkg, path in _modules()
                if name.split('.')[:2] == ['hfd_control', 'contract']]
    assert len(contract) >= 5, contract            # the package and its modules
    bad = [(name, m) for name, is_pkg, path in contract for m in _imports(name, is_pkg, path)
           if m.split('.')[0] not in sys.stdlib_module_names
           and _layer(m) != 'hfd_control.contract']
    assert not bad, f'hfd_control.contract may import only the standard library, found {bad}'
