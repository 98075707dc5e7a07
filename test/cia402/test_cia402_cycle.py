"""The ROS-free parts of issue 17 on their own: cycle statistics and their diagnostic levels, the
cycle-timing policy, the real-time request, the loopback UDP bus, the free-running drives'
master-loss watchdog (0x1016 / 0x6007) and real-time plant, the watchdog's configuration."""
import contextlib
import dataclasses
import math
import socket
import time

import can
import numpy as np
import pytest

from hfd_control.cia402 import od
from hfd_control.cia402.cycle import CyclePolicy, CycleStats, Level, diagnostic_level
from hfd_control.cia402.errors import BusError, UnitsConfigError
from hfd_control.cia402.realtime import RealtimeRequest
from hfd_control.cia402.safety import Fault, SafetySupervisor
from hfd_control.cia402.sim_drive import DriveClock, SimulatedDrivePair
from hfd_control.cia402.state_machine import DriveState
from hfd_control.cia402.udp_bus import HOST, LoopbackUdpBus, free_segment, parse_channel
from hfd_control.cia402.units import BusConfig, CycleConfig, load_config
from hfd_control.core.plant import PlantParams, TwoMassPlant

PERIOD = 1e-3


def test_stats_mean_std_max_by_hand():
    s = CycleStats(PERIOD)
    # intervals 0.9, 1.0, 1.1 ms: mean 1.0 ms, sample std 0.1 ms (by hand: sqrt(0.02/2) ms)
    s.begin(0, False)
    s.end(None, 0.2e-3)
    for iv, ex in ((0.9e-3, 0.3e-3), (1.0e-3, 1.2e-3), (1.1e-3, 0.4e-3)):
        s.begin(0, False)
        s.end(iv, ex)
    w = s.window()
    assert w['periodicity_mean_us'] == pytest.approx(1000.0, abs=1e-9)
    assert w['periodicity_std_us'] == pytest.approx(100.0, rel=1e-9)
    assert w['periodicity_max_us'] == pytest.approx(1100.0)
    assert w['execution_time_mean_us'] == pytest.approx((0.2 + 0.3 + 1.2 + 0.4) / 4 * 1e3)
    assert w['execution_time_max_us'] == pytest.approx(1200.0)
    assert w['overruns'] == 1                       # 1.2 ms > the 1 ms period
    assert s.take_window()['cycles'] == 4
    assert math.isnan(s.window()['periodicity_mean_us'])     # a new window
    assert s.as_dict()['cycles'] == 4 and s.as_dict()['overruns'] == 1


def test_missed_and_late_run_lengths():
    s = CycleStats(PERIOD)
    for missed, late in ((0, True), (0, True), (2, False), (1, True), (0, False)):
        s.begin(missed, late)
    assert (s.missed, s.late) == (3, 3)
    assert s.consecutive_late == 0 and s.consecutive_missed == 0
    s.begin(1, True)
    s.begin(2, True)
    assert (s.consecutive_missed, s.consecutive_late) == (3, 2)


def window(mean=1000.0, std=10.0, exec_mean=100.0, missed=0, overruns=0):
    return {'periodicity_mean_us': mean, 'periodicity_std_us': std,
            'execution_time_mean_us': exec_mean, 'missed_cycles': missed, 'overruns': overruns}


@pytest.mark.parametrize('w, level', [
    (window(), Level.OK),
    (window(mean=1060.0), Level.WARN),          # 6 % > 5 % warn (config/cia402.yaml)
    (window(mean=1110.0), Level.ERROR),         # 11 % > 10 % error
    (window(std=150.0), Level.WARN),            # 15 % > 10 %
    (window(std=260.0), Level.ERROR),           # 26 % > 25 %
    (window(exec_mean=600.0), Level.WARN),      # 60 % > 50 %
    (window(exec_mean=850.0), Level.ERROR),     # 85 % > 80 %
    (window(missed=1), Level.WARN),
])
def test_diagnostic_levels_against_thresholds(w, level):
    got, reasons = diagnostic_level(w, PERIOD, CycleConfig())
    assert got is level, reasons
    assert bool(reasons) == (level is not Level.OK)


def test_policy_latches_cycle_timing_at_n_in_a_row():
    sup = SafetySupervisor(load_config().safety, (444.0, 400.0))
    policy = CyclePolicy(CycleConfig(max_consecutive_late=3), sup)
    s = CycleStats(PERIOD)
    for k in range(2):
        s.begin(0, True)
        assert policy.check(s, k) is None
    s.begin(0, False)                                # the run of late cycles is broken
    for k in range(3):
        s.begin(0, True)
        reason = policy.check(s, k)
    assert reason == '3 late commands in a row (limit 3) at cycle 2'
    assert Fault.CYCLE_TIMING in sup.faults
    assert sup.cycle(3, 0.0, False).force_N == (0.0, 0.0)       # torque 0 that cycle
    off = CyclePolicy(CycleConfig(), SafetySupervisor(load_config().safety, (1.0, 1.0)))
    s = CycleStats(PERIOD)
    for k in range(1000):
        s.begin(5, True)
    assert off.check(s, 1000) is None                            # 0 = off (the default)


def test_bad_settings_are_refused_with_the_allowed_range():
    with pytest.raises(ValueError, match='priority must be an integer 0..99'):
        RealtimeRequest(priority=120)
    with pytest.raises(ValueError, match='cpu affinity must name CPUs'):
        RealtimeRequest(cpus=frozenset({999}))
    with pytest.raises(UnitsConfigError, match='consumer_heartbeat_ms .* must be greater'):
        BusConfig(master_heartbeat_ms=10, consumer_heartbeat_ms=10)
    with pytest.raises(UnitsConfigError, match='abort_connection_option must be an integer 0..3'):
        BusConfig(abort_connection_option=7)
    with pytest.raises(UnitsConfigError, match='warn_pct .* must be <='):
        CycleConfig(periodicity_std_warn_pct=30.0, periodicity_std_error_pct=20.0)
    with pytest.raises(BusError, match='channel must be a UDP port number'):
        parse_channel('can0')


def test_udp_bus_is_loopback_only_and_keeps_frame_order():
    base = free_segment(47700)
    a, b = LoopbackUdpBus(str(base)), LoopbackUdpBus(str(base))
    try:
        assert HOST == '127.0.0.1'
        assert a._sock.getsockname() == (HOST, base) and b._sock.getsockname()[0] == HOST
        assert all(peer[0] == HOST for peer in a._slots | b._slots)
        assert a.recv(0.1) is None                  # a learns b from b's hello (no frame)
        msgs = [can.Message(arbitration_id=i, data=bytes([i & 0xFF] * (i % 9)),
                            is_extended_id=False) for i in (0x201, 0x202, 0x80)]
        a.send_batch(msgs)
        got = [b.recv(1.0) for _ in msgs]
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == \
            [(m.arbitration_id, bytes(m.data)) for m in msgs]
        assert a.recv(0.05) is None                 # as on CAN: not its own frames
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        with pytest.raises(OSError):                # the slot is taken
            sock.bind((HOST, base))
        sock.close()
    finally:
        a.shutdown()
        b.shutdown()


def free_pair(consumer_ms=25, option=od.ABORT_QUICK_STOP):
    """Two FREE drives in operation enabled with 0x1016 / 0x6007 set, not on a bus."""
    cfg = load_config()
    pair = SimulatedDrivePair(cfg, TwoMassPlant(PlantParams(), PERIOD), None,
                              clock=DriveClock.FREE)
    for d in pair.drives:
        d.machine.state = DriveState.OPERATION_ENABLED
        d.node.set_data(od.MODES_OF_OPERATION, 0, bytes([od.MODE_CYCLIC_SYNC_TORQUE]))
        d.node.set_data(od.CONSUMER_HEARTBEAT, 1,
                        ((127 << 16) | consumer_ms).to_bytes(4, 'little'))
        d.node.set_data(od.ABORT_CONNECTION_OPTION, 0, option.to_bytes(2, 'little'))
        d.torque_per_mille = 100
    return pair


def test_heartbeat_loss_quick_stops_after_the_consumer_time():
    pair = free_pair()
    t = 0.0
    pair.tick(t)                                    # starts the run (both enabled)
    pair.heartbeats[127] = t
    pair.tick(t + 0.0249)                           # within the 25 ms consumer time
    assert pair.events == []
    pair.tick(t + 0.0251)
    assert [e.drive for e in pair.events] == ['screw_drive', 'linear_motor']
    for d in pair.drives:
        assert d.machine.state is DriveState.QUICK_STOP_ACTIVE and d.torque_per_mille == 0
        assert d.error_code == od.HEARTBEAT_ERROR_CODE
    pair.tick(t + 0.2)
    assert len(pair.events) == 2                    # one reaction per loss


@pytest.mark.parametrize('option, state', [(od.ABORT_FAULT, DriveState.FAULT_REACTION_ACTIVE),
                                           (od.ABORT_DISABLE_VOLTAGE,
                                            DriveState.SWITCH_ON_DISABLED)])
def test_abort_connection_options(option, state):
    pair = free_pair(option=option)
    pair.tick(0.0)
    pair.heartbeats[127] = 0.0
    pair.tick(0.03)
    assert all(d.machine.state is state and d.torque_per_mille == 0 for d in pair.drives)


def test_no_heartbeat_seen_or_consumer_off_means_no_reaction():
    pair = free_pair()
    pair.tick(0.0)
    pair.tick(10.0)                                 # monitoring starts with a heartbeat
    off = free_pair(consumer_ms=0)
    off.tick(0.0)
    off.heartbeats[127] = 0.0
    off.tick(10.0)
    assert pair.events == [] and off.events == []


def test_free_plant_runs_in_real_time_with_the_held_torque():
    """The plant runs in physical time: after T seconds it has integrated T (to the nearest
    50 µs substep) with the torque held, however the ticks fall (no SYNC needed after the
    first cycle SYNC, which starts the run: docs/real_drives.md)."""
    pair = free_pair()
    pair.tick(4.0)                                  # enabled, but no cycle SYNC yet:
    assert pair.n == 0 and not pair.running         # the run has not started
    pair.start_run(5.0)                             # t0 = 5 s (the master's first cycle SYNC)
    pair.tick(5.0)
    for t in (5.0004, 5.0031, 5.0032, 5.0103):      # irregular ticks
        pair.tick(t)
    assert pair.n == 10                             # whole samples by 5.0103 s
    # reference: 10 ZOH samples of dt, then 0.3 ms (6 substeps of 50 µs) with the same torque
    ref = TwoMassPlant(PlantParams(), PERIOD)
    rest = TwoMassPlant(PlantParams(), 0.3e-3)
    f1, f2 = (d.force_N for d in pair.drives)
    for _ in range(10):
        ref.update(f1, f2, 0.0)
    rest.x = ref.x
    rest.update(f1, f2, 0.0)
    # the substep maps are composed products of the 50 µs step: equal to 1e-12 relative
    assert np.allclose(pair.plant.output(), rest.output(), rtol=1e-12, atol=0.0)


def test_free_plant_samples_at_the_sync_instant():
    """A SYNC 0.4 ms into a sample measures the plant there (not at the last sample boundary):
    the substep map of 8 x 50 µs is the ZOH step of 0.4 ms (same torque), 1e-12 relative."""
    pair = free_pair()
    pair.start_run(0.0)
    pair.tick(2.0e-3 + 0.4e-3)
    ref = TwoMassPlant(PlantParams(), 2.4e-3)
    ref.update(*(d.force_N for d in pair.drives), 0.0)
    assert pair.n == 2
    assert np.allclose(pair.plant.output(), ref.output(), rtol=1e-12, atol=0.0)


def test_default_units_file_watchdog_values():
    bus = load_config().bus
    # config/cia402.yaml: 10 ms heartbeat, 25 ms consumer time, quick stop; dataclass defaults
    assert (bus.master_node_id, bus.master_heartbeat_ms, bus.consumer_heartbeat_ms,
            bus.abort_connection_option) == (127, 10, 25, od.ABORT_QUICK_STOP)
    assert dataclasses.asdict(BusConfig())['consumer_heartbeat_ms'] == 25


def test_split_cycle_runs_update_then_is_late_then_write_with_the_periods_passed():
    """cycle 'chain' (docs/real_drives.md): read -> update, then the late check, then the
    write; the first cycle only writes (sample 0 was published at enable); a cycle that
    starts more than a period late passes the periods since the last one (missed + 1)."""
    import threading
    import time as _time
    from hfd_control.cia402.cycle import HardwareCycle
    calls, done = [], threading.Event()

    def update(periods):
        calls.append(('update', periods))
        if sum(1 for c in calls if c[0] == 'update') == 2:
            _time.sleep(3.5 * PERIOD)               # this cycle overruns by > 2 periods

    def step():
        calls.append(('write',))
        if sum(1 for c in calls if c[0] == 'write') >= 5:
            done.set()
    sup = SafetySupervisor(load_config().safety, (1000.0, 1000.0))
    cyc = HardwareCycle(1.0 / PERIOD, step, lambda: calls.append(('late',)) and False,
                        CyclePolicy(CycleConfig(), sup), lambda: 0, update=update)
    cyc.start()
    assert done.wait(5.0), 'the cycle did not run 5 times within 5 s'
    cyc.stop()
    assert calls[:2] == [('late',), ('write',)]                  # first cycle: write only
    assert [c[0] for c in calls[2:5]] == ['update', 'late', 'write']
    updates = [c[1] for c in calls if c[0] == 'update']
    assert all(p >= 1 for p in updates)
    assert updates[2] >= 3 and cyc.stats.missed >= 2           # 3.5 periods: >= 2 skipped
    assert cyc.stats.as_dict()['cpu_time_mean_us'] >= 0.0


def test_the_cycle_gives_the_collector_and_switch_interval_back():
    """A cycle that froze the collector (GcMode.FREEZE, the default) and shortened the switch
    interval puts both back when it stops: in a shared process (a test run, a node container)
    a frozen collector keeps every object of before the start alive for good (in the test
    suite: DDS participants of earlier tests, seen as foreign writers on a reused domain)."""
    import gc
    import sys
    from hfd_control.cia402.cycle import CyclePolicy, HardwareCycle
    from hfd_control.cia402.realtime import GcMode, RealtimeRequest
    switch = sys.getswitchinterval()
    assert gc.isenabled() and gc.get_freeze_count() == 0
    sup = SafetySupervisor(load_config().safety, (1000.0, 1000.0))
    cyc = HardwareCycle(1000.0, lambda: None, lambda: False, CyclePolicy(CycleConfig(), sup),
                        lambda: 0, realtime=RealtimeRequest(gc=GcMode.FREEZE))
    cyc.start()
    deadline = time.monotonic() + 5.0
    while cyc.grant is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert cyc.grant is not None and cyc.grant.gc == 'freeze'
    cyc.stop()
    assert gc.get_freeze_count() == 0          # unfrozen (was > 0 while the cycle ran)
    assert gc.isenabled()
    assert sys.getswitchinterval() == switch   # 5 ms default, exactly as before


@contextlib.contextmanager
def enabled_hardware(name):
    """A Cia402Hardware on python-can's virtual bus with a real simulated drive pair (real
    canopen stacks), configured and enabled at sample 0, reading as the cycle thread does."""
    from hfd_control.cia402.hardware import Cia402Hardware
    from cia402_rig import unique_channel
    cfg = load_config()
    channel = unique_channel(name)
    pair = SimulatedDrivePair(cfg, TwoMassPlant(PlantParams(), PERIOD), None,
                              channel=channel).start()
    hw = Cia402Hardware(cfg, 1.0 / PERIOD, interface='virtual', channel=channel)
    try:
        hw.configure()
        assert hw.enable().k == 0
        hw.driver.master.receive_in_cycle()         # as the cycle thread does
        yield hw, pair
    finally:
        hw.shutdown()
        pair.stop()


def test_stamp_advance_after_missed_periods_follows_the_drives_clock():
    """Issue 17: after missed periods a free-running drive pair has run on (the sample read
    is ``periods`` later: stamp k + periods); a SYNC-clocked pair (the in-process simulated
    drives) integrates one sample per SYNC however long it took, so the stamp advances 1
    (Cia402Hardware.sync_clocked_drives). Real canopen stacks on python-can's virtual bus."""
    with enabled_hardware('advance') as (hw, pair):
        for sync_clocked, want in ((False, 3), (True, 4)):
            hw.sync_clocked_drives = sync_clocked
            hw.write()
            fb = hw.read(0.5, periods=3)           # two periods missed
            assert fb is not None and fb.k == want
        assert pair.n == 2                          # two SYNCs after enable: two samples


def test_stamp_cap_counts_from_the_last_sample_with_feedback():
    """Issue 17: the stamp may run at most max_lead samples ahead of the last sample the chain
    saw (its StampGate drops a sample further ahead as 'future', and every later one: the 60 s
    soak went deaf at 45 s, 13,943 joint states dropped). Reads without feedback (no SYNC sent
    here, so no TPDO) advance the driver's count but not that reference."""
    with enabled_hardware('cap') as (hw, _):
        for _ in range(2):                          # feedback lost twice, 4 periods each
            assert hw.read(0.01, periods=4, max_lead=10) is None
        assert hw.driver.k == 8
        hw.write()
        fb = hw.read(0.5, periods=20, max_lead=10)
        assert fb is not None and fb.k == 10        # 0 + max_lead, not 8 + 20 or 8 + 10


def test_split_cycle_writes_at_the_sync_phase():
    """Issue 17: the SYNC (the drives' sampling instant) goes out ``sync_phase`` periods after
    the cycle's deadline, not when the chain is done; the idle wait is not execution time; a
    chain that ends after the phase writes at once and is counted (``late_syncs``). 50 Hz
    (20 ms) so that a loaded machine's wake-up latency (ms) stays small against the phase."""
    from hfd_control.cia402.cycle import CyclePolicy, HardwareCycle
    from hfd_control.cia402.realtime import GcMode, RealtimeRequest
    sup = SafetySupervisor(load_config().safety, (1000.0, 1000.0))
    times, slow = [], {'on': False}

    def update(periods):
        times.append(['u', time.monotonic()])
        if slow['on']:
            time.sleep(0.015)                       # the chain ends after the 10 ms phase

    def step():
        times.append(['w', time.monotonic()])
    cyc = HardwareCycle(50.0, step, lambda: False, CyclePolicy(CycleConfig(), sup), lambda: 0,
                        realtime=RealtimeRequest(gc=GcMode.AUTO), update=update,
                        sync_phase=0.5)
    cyc.start()
    try:
        deadline = time.monotonic() + 10.0
        while len(times) < 20 and time.monotonic() < deadline:
            time.sleep(0.005)
        fast_exec_s = cyc.stats.total_exec.mean     # the 10 ms waits are not execution time
        slow['on'] = True
        n = len(times)
        while len(times) < n + 10 and time.monotonic() < deadline:
            time.sleep(0.005)
    finally:
        cyc.stop()
    gaps = [b[1] - a[1] for a, b in zip(times, times[1:]) if a[0] == 'u' and b[0] == 'w']
    fast, late = sorted(gaps[:8]), gaps[-3:]
    # the write waits for the phase: 10 ms after the deadline, i.e. >= 8 ms after the update
    # started when the cycle woke within 2 ms of it (most do; a cycle that woke late has less
    # of the phase left: the median); the slow chain writes at once, after its 15 ms
    assert fast[len(fast) // 2] >= 0.008, fast
    assert all(g >= 0.015 for g in late), late
    assert fast_exec_s < 0.005, fast_exec_s         # (with the waits it would be >= 10 ms)
    assert cyc.stats.late_syncs >= 3
