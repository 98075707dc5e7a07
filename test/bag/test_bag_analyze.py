"""analyze: the run's metrics from its bag alone, and the figures (issue 4, must show)."""
import json
import math

import pytest

from hfd_control import analyze
from hfd_control.runs.offline import write_offline_bag
from hfd_control.bag.reader import BagReader
from hfd_control.nodes.recorder import stamp_from_cdr

REL_TOL = 1e-9   # issue 4: metrics from the bag equal the run's JSON within 1e-9 relative


@pytest.fixture(scope='module')
def run_bags(tmp_path_factory):
    """Offline runs (0.05 s = 500 samples) of two allocators, each with its bag and JSON."""
    from hfd_control.core.scenario import load_scenario

    out = []
    for allocator in ('pb', 'none'):
        sc = load_scenario(allocator=allocator, duration_s=0.05)
        path = tmp_path_factory.mktemp('analyze') / allocator
        out.append((path, write_offline_bag(sc, path), sc))
    return out


def test_bag_holds_one_message_per_sample_on_each_sampled_topic(run_bags):
    path, metrics, sc = run_bags[0]
    with BagReader(path) as bag:
        stamps = {}
        for msg in bag.messages():
            stamps.setdefault(msg.topic, []).append(stamp_from_cdr(msg.data))
        audit = bag.audit()
    dt_ns = round(sc.dt * 1e9)
    for topic, values in stamps.items():
        assert values == [k * dt_ns for k in range(sc.n_steps)], topic
        assert audit[topic].published == audit[topic].written == sc.n_steps


def test_analyze_json_equals_the_run_json(run_bags, capsys):
    paths = [str(p) for p, _, _ in run_bags]
    assert analyze.main(paths + ['--json', '--no-progress']) == 0
    results = json.loads(capsys.readouterr().out)
    for res, (_, expected, _) in zip(results, run_bags):
        assert set(res) == set(expected)
        for key, value in expected.items():
            if key == 'wall_s':        # loop time of the run vs. receive-time span: not a metric
                continue
            if isinstance(value, float):
                assert math.isclose(res[key], value, rel_tol=REL_TOL, abs_tol=0.0), key
            else:
                assert res[key] == value, key


def test_plot_writes_both_figures(run_bags, tmp_path):
    paths = [str(p) for p, _, _ in run_bags]
    assert analyze.main(paths + ['--plot', str(tmp_path / 'fig'), '--no-progress']) == 0
    for name in ('fig_3_7_error_forces.png', 'fig_3_8_force_spectra.png'):
        data = (tmp_path / 'fig' / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000


def test_analyze_refuses_a_bag_without_run_description(tmp_path, capsys):
    from hfd_control.bag.writer import BagWriter
    writer = BagWriter(tmp_path / 'plain')
    writer.close()
    assert analyze.main([str(tmp_path / 'plain'), '--no-progress']) == 1
    assert 'no run description' in capsys.readouterr().err
