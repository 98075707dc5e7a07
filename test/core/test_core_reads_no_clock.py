"""STYLE §5: the control core never reads a clock; the runners time the runs (issue 10, item 2:
``wall_s`` of an offline row is timed by ``hfd_sim.run``, not by ``core.simulation``)."""
import ast
from pathlib import Path

CORE = Path(__file__).resolve().parents[2] / 'hfd_control' / 'core'
CLOCK_MODULES = {'time', 'datetime'}


def test_no_core_module_imports_a_clock():
    found = []
    for path in sorted(CORE.rglob('*.py')):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or '']
            else:
                continue
            found += [f'{path.relative_to(CORE)}:{node.lineno} {name}' for name in names
                      if name.split('.')[0] in CLOCK_MODULES]
    assert not found, f'the core reads no clock (a runner times the run): {found}'


def test_offline_run_of_the_core_has_no_wall_time():
    from hfd_control.core.scenario import load_scenario
    from hfd_control.core.simulation import run_offline
    metrics = run_offline(load_scenario(allocator='none', duration_s=0.01)).metrics
    assert 'wall_s' in metrics and metrics['wall_s'] is None


def test_the_runner_times_the_offline_loop():
    from hfd_control.core.scenario import load_scenario
    from hfd_sim.run import run_offline_timed
    metrics = run_offline_timed(load_scenario(allocator='none', duration_s=0.01))
    assert metrics['wall_s'] > 0.0
