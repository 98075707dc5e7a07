"""The per-sample join of a node's inputs (nodes/inputs.py) and the time owner's command gate
(nodes/time_owner.py), without a graph: every arrival order of one sample's inputs."""
import itertools

import pytest

from hfd_control.nodes.inputs import SampleInputs
from hfd_control.nodes.time_owner import CommandGate

DT = 100_000    # 10 kHz [ns]


@pytest.mark.parametrize('order', list(itertools.permutations(['u0', 'u', 'v_applied'])))
def test_a_sample_is_complete_when_its_last_input_arrives_in_any_order(order):
    inputs = SampleInputs({'u': (0.0, 0.0), 'v_applied': 0.0}, queued=('u0',))
    done = []
    for name in order:
        done.append(inputs.put(name, DT, name))
        if name == 'u0':                            # the next sample's u0 comes early
            assert inputs.put('u0', 2 * DT, (9.0, 9.0)) is False
    assert done == [False, False, True]
    assert inputs.pop('u0') == 'u0'                 # the queued value of sample 1
    assert inputs.value['u'] == 'u' and inputs.value['v_applied'] == 'v_applied'
    assert not inputs.complete(2 * DT)              # u of sample 2 is not in yet
    assert inputs.put('u', 2 * DT, (1.0, 2.0)) is False
    assert inputs.put('v_applied', 2 * DT, 0.5) is True and inputs.pop('u0') == (9.0, 9.0)


def test_queued_samples_that_can_no_longer_complete_are_dropped():
    inputs = SampleInputs({'u': 0.0}, queued=('u0',), depth=4)
    for k in range(3):
        inputs.put('u0', k * DT, k)
    assert inputs.put('u', 2 * DT, 'u') is True     # u0 of samples 0 and 1 never got a u
    assert inputs.pop('u0') == 2
    assert not inputs.complete(None)


def test_a_consumed_input_waits_for_its_next_sample():
    inputs = SampleInputs({'z': None, 'ref': None})
    assert inputs.put('ref', DT, 'r') is False and inputs.put('z', DT, 'z') is True
    inputs.consume('z')
    assert not inputs.has('z') and inputs.has('ref') and not inputs.complete(DT)


def test_lockstep_plant_gate_takes_only_the_command_of_sample_k():
    gate = CommandGate(ordered=False)
    assert gate.check(0, None) == 'future'                   # before sample 0
    assert gate.check(0, 0) is None
    assert gate.check(0, DT) == 'stale'                      # sample 0 again at sample 1
    assert gate.check(7 * DT, DT) == 'future'
    assert gate.check(DT, DT) is None
    assert gate.check(DT, None, done=True) == 'stale'       # after the last sample


def test_free_running_driver_gate_takes_a_command_up_to_the_watchdog_age():
    gate = CommandGate(max_age_ns=3 * DT)                     # watchdog of 3 cycles
    assert gate.check(10 * DT, 12 * DT) is None               # 2 cycles old
    assert gate.check(10 * DT, 12 * DT) == 'out_of_order'    # the same stamp again
    assert gate.check(8 * DT, 12 * DT) == 'out_of_order'
    assert gate.check(11 * DT, 15 * DT) == 'stale'            # 4 cycles old
    assert gate.check(16 * DT, 15 * DT) == 'future'
    assert gate.check(15 * DT, 15 * DT) is None and gate.last_ns == 15 * DT
