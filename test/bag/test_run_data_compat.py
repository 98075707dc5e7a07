"""Bags recorded before a field existed still rebuild their scenario (bag.run_data).

A bag stores its scenario's repr and the rebuild must match it. Fields added later (the optimal
allocator's design, the raw force limits of issue 9, the Ch. 2 nominal controller) are left out
of the repr at their pre-existing meaning, so an older bag's stored repr still matches.
"""
from hfd_control.runs.run_data import PREFIX, run_data, scenario_from_run_data
from hfd_control.core.scenario import load_scenario


def test_a_bag_from_before_raw_limits_rebuilds():
    sc = load_scenario(allocator='pb', duration_s=0.5).with_raw_limit(None)
    data = run_data(sc)
    stored = data[PREFIX + 'scenario_repr']
    # what a bag of the previous version held: no raw limit key, none of the later fields
    assert 'raw_limit' not in stored and 'optimal=' not in stored and 'nominal=' not in stored
    del data[PREFIX + 'raw_limit_N']
    assert scenario_from_run_data(data) == sc


def test_a_bag_with_raw_limits_rebuilds_them():
    sc = load_scenario(allocator='optimal', duration_s=0.5, seed=3).with_raw_limit((300.0, 800.0))
    rebuilt = scenario_from_run_data(run_data(sc))
    assert rebuilt == sc
    assert rebuilt.saturation.raw_limit == (300.0, 800.0) and rebuilt.seed == 3
