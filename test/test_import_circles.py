"""No import circle among the modules of ``hfd_control`` and ``hfd_sim`` (issue 20).

The graph is the one ``test/bench/structure.py`` prints: every ``import`` / ``from ... import``
of every file, those inside functions included (a lazy import that closes a circle is a circle
all the same), read with :mod:`ast`; a circle is a strongly connected component of more than one
module (Tarjan).
"""
import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location('structure',
                                               ROOT / 'test' / 'bench' / 'structure.py')
structure = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(structure)

#: Circles known and left for now, each with why (none: the last, controller_id <-> optimal,
#: was broken by core/nominal_loop.py).
KNOWN: set = set()


def test_the_detector_finds_a_circle_and_only_a_circle():
    # a -> b -> c -> a is one circle; d -> a hangs off it and is not part of it
    graph = {'a': {'b'}, 'b': {'c'}, 'c': {'a'}, 'd': {'a'}, 'e': set()}
    assert structure.cycles(graph) == [['a', 'b', 'c']]
    assert structure.cycles({'a': {'b'}, 'b': set()}) == []


def test_the_scan_sees_lazy_and_relative_imports():
    graph = structure.import_graph(structure.modules())
    # inside a function (factory.check_allocator_design builds through it), and relative
    assert 'hfd_control.core.sample_order' in graph['hfd_control.core.robust']
    assert 'hfd_control.core.input_checks' in graph['hfd_control.core.factory']
    assert 'hfd_control.bag.recover' in graph['hfd_control.bag.writer']      # in a method


def test_no_import_circle():
    circles = structure.cycles(structure.import_graph(structure.modules()))
    new = [c for c in circles if tuple(c) not in KNOWN]
    assert not new, ('import circles (strongly connected modules; break each by moving what '
                     f'both sides need into a module below them): {new}')
