"""The driver node's run without ROS (issue 20, item 5): :class:`DriverSettings` from parameter
values, :class:`DriverRun` against simulated drives on python-can's virtual bus with a plain
:class:`DriverPort` (the node's side), and the graph check. No rclpy is imported.
"""
import math
import os

import pytest

from cia402_rig import unique_channel
from hfd_control.cia402.driver_run import DriverRun, missing_endpoints
from hfd_control.cia402.driver_settings import (SIMULATE_DRIVES_REMOVED, CycleMode,
                                                DriverSettings, GraphWait)
from hfd_control.cia402.hardware import Cia402Hardware
from hfd_control.cia402.units import load_config
from hfd_control.cia402.virtual_drives import start_virtual_drives
from hfd_control.core.scenario import load_scenario
from hfd_control.core.simulation import build_loop

SCENARIO = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'scenarios',
                        'cia402_1khz.yaml')
#: the driver's parameter defaults (nodes/cia402_driver.py DRIVER_PARAMS)
VALUES = dict(units_file='', interface='virtual', channel='', simulate_drives=False,
              wait_for_graph='lockstep', cycle='thread', rt_priority=0, rt_cpus='',
              rt_lock_memory=False, rt_gc='freeze', step_timeout_s=0.5, stall_timeout_s=5.0,
              max_stamp_lead_s=1.0)
#: 10 samples at 1 kHz: duration 0.01 s x rate 1000 Hz (the scenario's n_steps)
N_STEPS = 10


def test_settings_from_the_parameter_values():
    s = DriverSettings.from_values(VALUES, lockstep=True)
    assert (s.units_file, s.interface, s.channel) == (None, 'virtual', None)
    assert s.wait_for_graph is GraphWait.LOCKSTEP and s.cycle is CycleMode.THREAD
    assert not s.chain and not s.timer              # lock-step: neither free-running form
    free = DriverSettings.from_values(dict(VALUES, cycle='timer', rt_cpus='0'), lockstep=False)
    assert free.timer and free.realtime.cpus == frozenset({0})


@pytest.mark.parametrize('change, message', [
    ({'simulate_drives': True}, 'simulate_drives was removed'),
    ({'rt_cpus': 'one'}, "rt_cpus must be comma-separated CPU numbers .* got 'one'"),
    ({'cycle': 'chain'}, "cycle 'chain' .* needs the nodes in this process on an "
                         "intra-process bus"),
    ({'wait_for_graph': 'all'}, "'all' is not a valid GraphWait"),
])
def test_bad_settings_are_refused_with_the_reason(change, message):
    with pytest.raises(ValueError, match=message):
        DriverSettings.from_values(dict(VALUES, **change), lockstep=False)


def test_the_refusal_of_simulate_drives_names_the_new_way():
    for way in ('hfd_sim.run --backend ros --plant cia402', 'hfd_control.cia402.sim_drives',
                'interface:=hfd_udp', 'docs/cia402_drives.md'):
        assert way in SIMULATE_DRIVES_REMOVED


def test_missing_endpoints_lists_what_the_graph_lacks():
    topics = [('/a', 1, 2, 'who a'), ('/own', 1, 1, 'me'), ('/b', 0, 1, 'who b')]
    pubs, subs = {'/a': 1}, {'/a': 1, '/b': 1}
    missing = missing_endpoints(topics, ['/own'], lambda t: pubs.get(t, 0),
                                lambda t: subs.get(t, 0))
    assert missing == ['2 subscriber(s) of /a (who a)']


class Port:
    """The node's side of a DriverRun, as plain Python (what the node publishes and ends)."""

    def __init__(self, values):
        self.k, self.running, self.values = 0, True, values
        self.samples, self.ended, self.faults = [], [], []
        self.foreign = self.cycle_diagnostics = self.started = self.timers = self.stops = 0
        self.last_ns = None

    def active(self):
        return self.running

    def publish_sample(self, fb):
        self.k = fb.k
        self.samples.append(fb.k)

    def finish(self, error):
        self.running = False
        self.ended.append(error)

    def faults_changed(self, latched):
        self.faults.append(latched)

    def step_chain(self):
        raise AssertionError('not a chain run')

    def publish_cycle_diagnostics(self):
        self.cycle_diagnostics += 1

    def foreign_writer(self):
        self.foreign += 1

    def last_command_ns(self):
        return self.last_ns

    def running_from_here(self):
        self.running = True
        self.started += 1

    def start_timer(self):
        self.timers += 1

    def cycle_started(self, grant):
        raise AssertionError('no cycle thread in these tests')

    def stop_cycle(self):
        self.stops += 1


@pytest.fixture
def lockstep_run():
    loop = build_loop(load_scenario(SCENARIO, allocator='none', duration_s=0.01))
    assert loop.scenario.n_steps == N_STEPS
    channel = unique_channel('run')
    drives = start_virtual_drives(loop, channel)
    settings = DriverSettings.from_values(dict(VALUES, channel=channel), lockstep=True)
    hardware = Cia402Hardware(load_config(), 1000.0, settings.interface, settings.channel)
    port = Port(VALUES)
    run = DriverRun(hardware, settings, N_STEPS, 1_000_000, port)
    try:
        hardware.configure()
        port.publish_sample(hardware.enable())
        yield run, port, drives
    finally:
        hardware.shutdown()
        drives.stop()


def test_a_lockstep_run_publishes_each_sample_and_ends_after_n_steps(lockstep_run):
    run, port, drives = lockstep_run
    for k in range(N_STEPS):
        assert port.running
        assert run.command(None, k * 1_000_000, (20.0, 10.0)) is None
        run.after_command(None, k * 1_000_000)
    # sample 0 at enable, 1..9 by the cycles; the 10th command's cycle reaches n_steps: like
    # plant_sim, sample n_steps is not published, and the run is complete (no error)
    assert port.samples == list(range(N_STEPS))
    assert port.ended == [None] and port.k == N_STEPS
    assert drives.sync_count >= N_STEPS


def test_a_non_finite_command_latches_and_goes_out_at_once(lockstep_run):
    run, port, drives = lockstep_run
    assert run.command('non_finite', 0, ()) == 'non_finite'
    run.after_command('non_finite', 0)             # sample 0's command: the cycle runs now
    assert port.samples == [0, 1] and run.supervisor.faulted
    assert 'NON_FINITE' in port.faults[-1]
    assert run.fault_message().startswith('FAULT latched (reset required): NON_FINITE')
    assert tuple(d.torque_per_mille for d in drives.drives) == (0, 0)
    # a stale command is dropped with its reason and runs no cycle
    assert run.command('stale', 0, ()) == 'stale'
    run.after_command('stale', 0)
    assert port.samples == [0, 1]


def test_a_foreign_writer_latches_once_and_sends_torque_zero(lockstep_run):
    run, port, drives = lockstep_run
    assert run.latch_foreign_writer('2 writers of /hfd/force_cmd') is True
    assert port.samples == [0, 1]                  # the torque-0 cycle went out at once
    assert tuple(d.torque_per_mille for d in drives.drives) == (0, 0)
    assert run.latch_foreign_writer('again') is False
    assert run.supervisor.faults[next(iter(run.supervisor.faults))] == \
        '2 writers of /hfd/force_cmd'


def test_the_watchdog_ends_a_stalled_lockstep_run(lockstep_run):
    run, port, _ = lockstep_run
    run.watch(now=run.published_at, tick=1, since_command_s=5.0, writer_problem=lambda: None)
    assert port.ended == []                        # 5.0 s is not more than stall_timeout_s
    run.watch(now=run.published_at, tick=1, since_command_s=5.01, writer_problem=lambda: None)
    assert port.ended == ['cia402_driver: no valid /hfd/force_cmd for 5.0 s at sample 0 (the '
                          'graph stalled); faults: none']


def test_the_watchdog_runs_a_cycle_for_a_late_command_and_checks_the_writer(lockstep_run):
    run, port, _ = lockstep_run
    # tick 5: a writer check (every 5 ticks); 0.51 s > step_timeout_s 0.5 s without a command
    run.watch(now=run.published_at + 0.51, tick=5, since_command_s=0.51,
              writer_problem=lambda: 'two writers')
    assert port.foreign == 1 and port.samples == [0, 1]
    assert port.cycle_diagnostics == 0             # every 100 ticks
    assert math.isclose(run.hardware.rate_hz, 1000.0)


def test_stop_text_says_what_went_out_last(lockstep_run):
    run, _, _ = lockstep_run
    run.hardware.shutdown()             # as the node's destroy: torque 0, disabled, bus closed
    assert run.stopped_text(True) == ('stopped by a signal (SIGINT/SIGTERM): target torque 0 0 '
                                      'per mille, controlwords 0x0000 0x0000, bus closed')
    assert run.stopped_text(False).startswith('stopped: target torque 0 0 per mille')


def test_the_estop_and_a_non_finite_reference_latch_their_faults(lockstep_run):
    run, port, drives = lockstep_run
    assert run.reference('non_finite', (math.nan,)) == 'non_finite'
    assert 'NON_FINITE' in port.faults[-1]
    run.estop(True, 'topic /hfd/estop')
    assert 'ESTOP' in port.faults[-1] and 'NON_FINITE' in port.faults[-1]
    assert run.reference(None, (0.0,)) is None     # a valid reference is taken, no change
    assert len(port.faults) == 2


def test_the_lifecycle_transitions_move_the_drives():
    """configure (bus open, drives disabled) -> activate (enabled, sample 0 published, the
    timer asked for: ``cycle: timer``) -> halt (deactivate: the run and the cycle stop, torque
    0, drives disabled) -> activate again (the sample count goes on) -> cleanup (bus closed):
    the node's transitions without ROS (test_cia402_lifecycle.py does them over ROS)."""
    from hfd_control.cia402.state_machine import DriveState
    loop = build_loop(load_scenario(SCENARIO, allocator='none', duration_s=0.01))
    channel = unique_channel('transitions')
    drives = start_virtual_drives(loop, channel)
    settings = DriverSettings.from_values(dict(VALUES, channel=channel, cycle='timer'),
                                          lockstep=False)
    hardware = Cia402Hardware(load_config(), 1000.0, settings.interface, settings.channel)
    port = Port(VALUES)
    port.running = False
    run = DriverRun(hardware, settings, N_STEPS, 1_000_000, port)
    try:
        assert run.configure() is None and hardware.connected
        assert all(d.machine.state is not DriveState.OPERATION_ENABLED for d in drives.drives)
        assert run.activate() is None
        assert port.running and port.started == 1 and port.timers == 1
        assert port.samples == [0]                      # sample 0 at enable
        assert [d.machine.state for d in drives.drives] == [DriveState.OPERATION_ENABLED] * 2
        run.command(None, 0, (20.0, 10.0))
        run.cycle()                                     # one timer tick: torque applied
        assert tuple(d.torque_per_mille for d in drives.drives) != (0, 0)
        run.halt()
        assert not port.running and port.stops == 1
        assert tuple(d.torque_per_mille for d in drives.drives) == (0, 0)
        assert [d.machine.state for d in drives.drives] == [DriveState.SWITCH_ON_DISABLED] * 2
        run.cycle()                                     # a queued tick after halt: nothing
        assert port.samples == [0, 1]
        assert run.activate() is None and port.samples[-1] > 1    # counting goes on
        run.halt()
        assert run.cleanup() is None and not hardware.connected
    finally:
        hardware.shutdown()
        drives.stop()


def test_a_failed_configure_says_why_and_closes_the_bus():
    """A drive whose rated torque 0x6076 is not the units file's: configure returns the
    reason (the node logs it and reports FAILURE) and the bus is closed again."""
    from hfd_control.cia402 import od
    loop = build_loop(load_scenario(SCENARIO, allocator='none', duration_s=0.01))
    channel = unique_channel('configure')
    drives = start_virtual_drives(loop, channel)
    config = load_config()
    drives.drives[0].node.sdo[od.MOTOR_RATED_TORQUE].raw = config.axes[0].rated_drive_units + 1
    settings = DriverSettings.from_values(dict(VALUES, channel=channel), lockstep=True)
    hardware = Cia402Hardware(config, 1000.0, settings.interface, settings.channel)
    run = DriverRun(hardware, settings, N_STEPS, 1_000_000, Port(VALUES))
    try:
        error = run.configure()
        assert error is not None and 'motor rated torque 0x6076' in error, error
        assert not hardware.connected
    finally:
        hardware.shutdown()
        drives.stop()
