"""The contract as a package (issue 20): ``hfd_control.contract`` re-exports every public name of
its modules (topics, stamps, codec, lti), so ``from hfd_control.contract import X`` means what it
meant when the contract was one module, and inside the package the imports run one way only.
Read from the source with :mod:`ast` (lazy imports included), plus the re-exported objects."""
import ast
import importlib
import pathlib

import hfd_control.contract as contract

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = ROOT / 'hfd_control' / 'contract'
#: module -> the modules of the package it may import (docs/architecture.md, "Layout")
BELOW = {'topics': set(), 'stamps': set(), 'codec': {'topics', 'stamps'},
         'lti': {'topics', 'codec'}}


def _tree(path: pathlib.Path) -> ast.Module:
    return ast.parse(path.read_text(), str(path))


def _public_definitions(module: str) -> set:
    names = set()
    for node in _tree(PACKAGE / f'{module}.py').body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):
            names.update(t.id for t in node.targets if isinstance(t, ast.Name))
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return {n for n in names if not n.startswith('_')}


def test_every_module_is_listed_and_documents_its_import_rule():
    modules = {p.stem for p in PACKAGE.glob('*.py')} - {'__init__'}
    assert modules == set(BELOW)
    for module in BELOW:
        doc = ast.get_docstring(_tree(PACKAGE / f'{module}.py'))
        assert doc and 'Import rule: the standard library' in doc, module


def test_all_is_every_public_name_of_the_modules_and_the_same_object():
    defined = {m: _public_definitions(m) for m in BELOW}
    union = set().union(*defined.values())
    assert sum(map(len, defined.values())) == len(union), 'a name defined in two modules'
    assert len(contract.__all__) == len(set(contract.__all__))
    assert set(contract.__all__) == union, set(contract.__all__) ^ union
    # the public names of contract.py before the split, + TOPIC_PLAN, PlanCodec, PLAN (the
    # latched plan of allocator.optimal.plan topic)
    assert len(union) == 63 + 3
    for module, names in defined.items():
        sub = importlib.import_module(f'hfd_control.contract.{module}')
        for name in names:
            assert getattr(contract, name) is getattr(sub, name), f'{module}.{name}'


def test_the_modules_import_downwards_only():
    for module, allowed in BELOW.items():
        found = set()
        for node in ast.walk(_tree(PACKAGE / f'{module}.py')):
            if isinstance(node, ast.ImportFrom):
                assert not node.level, f'{module}: relative import'
                name = node.module or ''
            elif isinstance(node, ast.Import):
                name = node.names[0].name
            else:
                continue
            if name == 'hfd_control.contract' or name.startswith('hfd_control.contract.'):
                assert name != 'hfd_control.contract', f'{module} imports the package (a circle)'
                found.add(name.split('.')[2])
        assert found <= allowed, f'{module} may import {sorted(allowed)} of the package: {found}'


def _names_taken_from_the_contract():
    """(file, name) of every ``from hfd_control.contract import name`` and every
    ``c.name`` with ``c`` the contract imported as a module, in the package and the tests."""
    here = pathlib.Path(__file__).resolve()
    files = [p for d in ('hfd_control', 'hfd_sim', 'test') for p in (ROOT / d).rglob('*.py')
             if PACKAGE not in p.parents and p != here]
    for path in files:
        tree = _tree(path)
        aliases = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module == 'hfd_control.contract':
                yield from ((path, a.name) for a in node.names)
            elif isinstance(node, ast.ImportFrom) and node.module == 'hfd_control':
                aliases |= {a.asname or a.name for a in node.names if a.name == 'contract'}
            elif isinstance(node, ast.Import):
                aliases |= {a.asname or a.name for a in node.names
                            if a.name == 'hfd_control.contract'}
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and ast.unparse(node.value) in aliases:
                yield path, node.attr


def test_every_name_the_tree_takes_from_the_contract_is_re_exported():
    taken = list(_names_taken_from_the_contract())
    assert len({n for _, n in taken}) >= 50       # the scan sees the nodes' and the runs' imports
    missing = sorted({(str(p.relative_to(ROOT)), n) for p, n in taken
                      if n not in contract.__all__})
    assert not missing, missing
