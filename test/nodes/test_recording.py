"""The in-process graph's recording wrapper (``hfd_sim.recording``) without ROS: blocks wrapped by
``record_loop`` and stepped in the offline order log exactly what ``core.simulation.run_loop``
logs itself, so the graph's JSON is computed from the offline run's arrays."""
import dataclasses

import numpy as np
import pytest

from hfd_control.core.simulation import SampleLog, loop_metrics, offline_loop, run_loop
from hfd_sim.recording import TAPS, record_loop
from node_helpers import short_scenario


@pytest.mark.parametrize('allocator,limit', [('pb', 100.0), ('optimal', None)])
def test_recorded_log_is_the_offline_log(allocator, limit):
    # ±100 N: the saturation handler corrects (v != v̂); optimal: the allocator reads z
    sc = short_scenario(allocator, 0.05).with_force_limit(limit)
    loop = offline_loop(sc)
    rec = record_loop(loop)
    log = run_loop(loop)
    for field in dataclasses.fields(SampleLog):
        np.testing.assert_array_equal(getattr(rec.log, field.name), getattr(log, field.name),
                                      err_msg=field.name)
    assert {name: rec.samples(name) for name in TAPS} == dict.fromkeys(TAPS, sc.n_steps)
    rec.unwrap()
    assert loop_metrics(loop, rec.log, 0.0) == loop_metrics(loop, log, 0.0)


def test_calls_past_the_end_are_not_recorded():
    sc = short_scenario('none', 0.01)
    loop = offline_loop(sc)
    rec = record_loop(loop)
    run_loop(loop)
    z_end = rec.log.z.copy()
    loop.plant.update(1.0, 2.0, 0.0)        # sample n: beyond the log
    loop.plant.output()
    np.testing.assert_array_equal(rec.log.z, z_end)
    assert rec.samples('plant') == sc.n_steps + 1
