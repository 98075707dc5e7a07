"""A run of the node graph recorded with ``record=``: one message per sample, nothing lost,
and ``analyze`` gives the run's own JSON back (issue 4, must show)."""
import math

from bag_helpers import next_domain
from hfd_control.runs import feed_drive
from hfd_control.bag.reader import BagReader
from hfd_control.nodes.recorder import SAMPLED_TOPICS, stamp_from_cdr

REL_TOL = 1e-9   # issue 4
NOT_FROM_BAG = {'wall_s', 'rtf', 'backend'}   # wall-clock facts of the run, not signals


def test_recorded_run_bag_matches_the_run(tmp_path, monkeypatch):
    from hfd_control.core.scenario import load_scenario
    from hfd_sim.graph import run_ros

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
    sc = load_scenario(allocator='pb', duration_s=0.05)     # 500 samples
    bag = tmp_path / 'pb'
    expected = run_ros(sc, record=str(bag), domain_id=next_domain())
    n, dt_ns = sc.n_steps, round(sc.dt * 1e9)
    with BagReader(bag) as reader:
        stamps = {}
        for msg in reader.messages():
            stamps.setdefault(msg.topic, []).append(stamp_from_cdr(msg.data))
        audit = reader.audit()
    for topic in SAMPLED_TOPICS & set(stamps):
        values = stamps[topic]
        if topic == '/hfd/allocation':   # v[k] goes out before sample k: v[n] is the extra one
            assert values == [k * dt_ns for k in range(n + 1)], topic
        else:
            assert values == [k * dt_ns for k in range(n)], topic
    assert SAMPLED_TOPICS <= set(stamps)
    for topic, a in audit.items():
        assert a.published == a.written and a.lost == 0, (topic, a)
    got = feed_drive.run_metrics(feed_drive.load_run(bag, progress=False))
    assert set(got) == set(expected) - NOT_FROM_BAG | {'wall_s'}
    for key, value in expected.items():
        if key in NOT_FROM_BAG or (key == 'infeasible_samples' and got[key] is None):
            continue   # no saturation diagnostics in a 0.05 s run (published once a second)
        if isinstance(value, float):
            assert math.isclose(got[key], value, rel_tol=REL_TOL, abs_tol=0.0), key
        else:
            assert got[key] == value, key
