"""The node graph runs the scenario's machine (not the model) and equals the offline run.

``config/scenarios/machine_mismatch.yaml``: a table 20 % heavier, a nut 25 % softer, damping
doubled, a 487 Hz mode, 10 N Coulomb friction and a 1.5 kHz current loop (core.machine), with
the allocators designed on the model. plant_sim takes ``Loop.plant`` (the machine): every metric,
the leak counter included, must be *equal* to the offline run's (float64 on the wire, same
blocks, same order).
"""
import dataclasses
from pathlib import Path

import pytest

from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import run_offline
from hfd_sim.graph import run_inprocess

SCENARIO = Path(__file__).resolve().parents[2] / 'config' / 'scenarios' / 'machine_mismatch.yaml'
RUN_KEYS_ONLY = {'wall_s', 'rtf', 'backend', 'exit_codes', 'unclean_exit'}


@pytest.mark.parametrize('allocator', ['pb', 'optimal'])
def test_graph_on_a_mismatched_machine_equals_offline(ros, allocator):
    # 0.35 s with the cut from 0.1 s: the allocation is moving force when the run ends
    sc = load_scenario(SCENARIO, allocator=allocator, duration_s=0.35)
    sc = sc.replace(disturbance=dataclasses.replace(sc.disturbance, t_on=0.1))
    off = run_offline(sc).metrics
    out = run_inprocess(sc, domain_id=ros.domain_id)
    for key, value in off.items():
        if key not in RUN_KEYS_ONLY:
            assert out[key] == value, key
    # and it is the machine that ran: the model gives other figures
    model = run_offline(sc.replace(machine=None)).metrics
    assert model['rms_err_um'] != off['rms_err_um']
