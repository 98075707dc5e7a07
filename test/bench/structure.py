"""Structure figures of the package (issue 20): import circles and the largest class/function.

``python test/bench/structure.py`` prints

* the import circles among the modules of ``hfd_control`` and ``hfd_sim`` (strongly connected
  components of the module import graph, every ``import`` / ``from ... import`` in a file,
  including those inside functions, so a lazy import that closes a circle counts too);
* the five largest classes and functions by source lines (``end_lineno - lineno + 1``), with the
  method count of each class.

It reads the source with :mod:`ast` and imports nothing of the package.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path
from typing import Dict, List, Set, Tuple

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ('hfd_control', 'hfd_sim')


def modules() -> Dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob('*.py')):
            parts = list(path.relative_to(ROOT).with_suffix('').parts)
            if parts[-1] == '__init__':
                parts = parts[:-1]
            out['.'.join(parts)] = path
    return out


def _resolve(name: str, known: Dict[str, Path]) -> str:
    """The longest known module prefix of ``name`` ('' if none)."""
    parts = name.split('.')
    while parts:
        cand = '.'.join(parts)
        if cand in known:
            return cand
        parts.pop()
    return ''


def import_graph(known: Dict[str, Path]) -> Dict[str, Set[str]]:
    graph: Dict[str, Set[str]] = {m: set() for m in known}
    for mod, path in known.items():
        is_pkg = path.name == '__init__.py'
        package = mod if is_pkg else mod.rpartition('.')[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: List[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ''
                if node.level:
                    up = package.split('.')
                    up = up[:len(up) - (node.level - 1)]
                    base = '.'.join(up + ([base] if base else []))
                targets = [f'{base}.{a.name}' for a in node.names] + [base]
            for t in targets:
                r = _resolve(t, known)
                if r and r != mod:
                    graph[mod].add(r)
    return graph


def cycles(graph: Dict[str, Set[str]]) -> List[List[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    stack: List[str] = []
    on: Set[str] = set()
    out: List[List[str]] = []
    sys.setrecursionlimit(10000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def sizes(known: Dict[str, Path]) -> Tuple[List[tuple], List[tuple]]:
    classes, functions = [], []
    for mod, path in known.items():
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            n = (node.end_lineno or node.lineno) - node.lineno + 1 if hasattr(node, 'lineno') \
                else 0
            if isinstance(node, ast.ClassDef):
                methods = sum(isinstance(b, (ast.FunctionDef, ast.AsyncFunctionDef))
                              for b in node.body)
                classes.append((n, f'{mod}.{node.name}', methods))
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions.append((n, f'{mod}:{node.name}'))
    return sorted(classes, reverse=True), sorted(functions, reverse=True)


def main() -> int:
    known = modules()
    graph = import_graph(known)
    circ = cycles(graph)
    print(f'{len(known)} modules, {sum(map(len, graph.values()))} import edges')
    print(f'import circles: {len(circ)}')
    for comp in circ:
        print('  ' + ' <-> '.join(comp))
    classes, functions = sizes(known)
    print('largest classes (lines, methods):')
    for n, name, methods in classes[:5]:
        print(f'  {n:5d}  {methods:3d}  {name}')
    print('largest functions (lines):')
    for n, name in functions[:5]:
        print(f'  {n:5d}  {name}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
