"""A simulated CiA 402 drive pair on a python-can bus, backed by the two-mass plant.

Two :class:`canopen.LocalNode` slaves (screw drive and linear motor, node ids from the units
file) share one :class:`~hfd_control.core.plant.TwoMassPlant`. They answer what the master in
:mod:`hfd_control.cia402.master` uses and nothing more:

* NMT (boot-up, pre-operational, operational) and SDO expedited/segmented transfers (the
  canopen SDO server) for the objects of :mod:`hfd_control.cia402.od`; 0x6041, 0x6064, 0x606C,
  0x6077 and 0x6061 read live values;
* any PDO mapping the master writes to 0x1400/0x1600 (RPDO) and 0x1800/0x1A00 (TPDO), decoded
  from the mapping entries; PDOs are processed only in NMT operational;
* SYNC-driven cycles, one per SYNC (CiA 301 synchronous PDOs):

  1. the controlword and target torque received since the previous SYNC take effect (one
     CiA 402 transition per SYNC; torque only in *operation enabled* and mode 10, clipped to
     0x6072);
  2. the plant is integrated over one sample ``dt`` with these forces (ZOH) and the cutting
     disturbance ``d[n]``, but only once both drives have been enabled: sample ``n = 0`` is the
     first SYNC that finds both in *operation enabled* (before that the machine is at rest);
  3. each synchronous TPDO is sent with the new statusword, encoder counts and velocity.

So the torque computed from the TPDOs of SYNC ``n`` acts over ``[n dt, (n + 1) dt)`` exactly as
in the lock-step simulation (zero computation delay). A real drive applies a synchronous target
at the next SYNC and so adds up to one cycle of delay; the 1 kHz / 2 kHz presets are selected
on the loop with it (:mod:`hfd_control.cia402.pid_design`).

Measurements are quantised as the encoders are (floor of position / resolution), forces as the
drive is (per mille of the rated torque): that is the only difference from ``plant_sim``.

That is the ``DriveClock.SYNC`` clock, the lock-step mode of the in-process tests. With
``DriveClock.FREE`` the drives run as drives do (:mod:`hfd_control.cia402.sim_drives` runs
them in their own process): the plant runs in real time, sample n over ``[t0 + n dt,
t0 + (n + 1) dt)`` of CLOCK_MONOTONIC (t0: the first SYNC that finds both drives enabled,
i.e. the master's first cycle after the enabling one), with the torque *last* set,
whether or not a SYNC came (:meth:`SimulatedDrivePair.tick`, called on the drives' own clock,
integrates up to its instant in :data:`SUBSTEP_S` substeps: physical time, so a SYNC samples the
plant at its own instant wherever it falls; docs/real_drives.md). A SYNC first brings the
plant up to its instant with the torque held, then latches the new controlword / target
torque (acting from then on) and samples the encoders for the TPDOs: the torque computed
from SYNC n's feedback acts from SYNC n + 1, one sample of computation delay as on a real
drive, and a late command leaves the old torque on.
The cutting disturbance acts only while both drives are in *operation enabled* (the cut needs
the feed): a quick-stopped table is not pushed on by the record.

**Master-loss watchdog** (CiA 301 0x1016, CiA 402 0x6007): each drive consumes the heartbeat
of the producer named in its 0x1016 sub 1 (``producer id << 16 | time [ms]``). Monitoring
starts with the first heartbeat received; when none came for the consumer time, a drive in
*operation enabled* reacts as its abort connection option code 0x6007 says (1 fault, 2 disable
voltage, 3 quick stop; 0 nothing), sets 0x603F = 0x8130 (heartbeat error) and applies torque
0 from that instant. The check runs on every :meth:`SimulatedDrivePair.tick` (free clock only:
in SYNC mode nothing moves without the master anyway).
"""
from __future__ import annotations

import enum
import struct
import threading
import time
from array import array
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple

import canopen
import numpy as np

from . import od as objects
from .state_machine import (CW_DISABLE_VOLTAGE, CW_QUICK_STOP, DriveState,
                            DriveStateMachine)
from .udp_bus import open_bus
from .units import AxisUnits, Cia402Config

INJECTED_ERROR_CODE = 0x2310        # CiA 402 EMCY code "continuous over-current", for tests


#: DriveClock.FREE: the plant's time step [s]. The plant runs in physical time (CLOCK_MONOTONIC),
#: so a SYNC samples the encoders and switches the torque within half of it of its instant
#: (0.25 µm at 10 mm/s), wherever the SYNC falls in the master's period.
SUBSTEP_S = 50e-6


class DriveClock(enum.Enum):
    """What advances the simulated plant."""

    SYNC = 'sync'       # one sample per SYNC (lock-step: the master steps the drives)
    FREE = 'free'       # the drives' own clock (tick): the last torque holds between SYNCs


class DriveEvent(NamedTuple):
    """Something a drive did on its own (for the fault drill's timing)."""

    t_monotonic: float          # [s] CLOCK_MONOTONIC (the same clock in every process)
    drive: str                  # axis name
    what: str                   # e.g. 'heartbeat lost: quick stop, torque 0'
    velocity_m_s: float         # [m/s] ż of that drive's mass at that instant
    #: [s] CLOCK_MONOTONIC of the last heartbeat received before it (heartbeat events; else nan)
    last_heartbeat_monotonic: float = float('nan')


_EMPTY: Dict[int, bytes] = {}
#: struct codes of the live objects a TPDO maps (CiA 402 data types)
_LIVE_CODES = {objects.STATUSWORD: 'H', objects.POSITION_ACTUAL: 'i',
               objects.VELOCITY_ACTUAL: 'i', objects.TORQUE_ACTUAL: 'h'}

_LIVE = (objects.STATUSWORD, objects.POSITION_ACTUAL, objects.VELOCITY_ACTUAL,
         objects.TORQUE_ACTUAL, objects.MODES_OF_OPERATION_DISPLAY, objects.ERROR_CODE)


class SimulatedDrive:
    """One CiA 402 slave: object dictionary, SDO server, NMT, the drive state machine."""

    def __init__(self, axis: AxisUnits, initial_counts: int = 0):
        self.axis = axis
        self.node = canopen.LocalNode(axis.node_id, objects.build_object_dictionary())
        self.machine = DriveStateMachine()
        self.offset_counts = int(initial_counts)
        self.position_counts = int(initial_counts)
        self.velocity_counts = 0
        self.torque_per_mille = 0
        self.error_code = 0
        self.pdo_dirty = True
        self.rpdo: Dict[int, List[Tuple[int, int, int]]] = {}
        self.tpdo: List[Tuple[int, int, List[Tuple[int, int, int]]]] = []
        self._packers: List[Optional[struct.Struct]] = []
        store = self._store = self.node.data_store
        store.setdefault(objects.MOTOR_RATED_TORQUE, {})[0] = \
            axis.rated_drive_units.to_bytes(4, 'little')
        self.node.add_read_callback(self._on_read)
        self.node.add_write_callback(self._on_write)

    # -- object dictionary hooks --------------------------------------------------------------
    def _on_read(self, index, subindex, od):
        if index not in _LIVE:
            return None
        return {objects.STATUSWORD: self.machine.statusword,
                objects.POSITION_ACTUAL: self.position_counts,
                objects.VELOCITY_ACTUAL: self.velocity_counts,
                objects.TORQUE_ACTUAL: self.torque_per_mille,
                objects.MODES_OF_OPERATION_DISPLAY: self.mode,
                objects.ERROR_CODE: self.error_code}[index]

    def _on_write(self, index, subindex, od, data):
        if 0x1400 <= index <= 0x1BFF:
            self.pdo_dirty = True

    def _int(self, index: int, subindex: int = 0, signed: bool = False) -> int:
        # what SDO and RPDO wrote is in the data store (no callback, no OD lookup: the per-SYNC
        # path); what was never written comes from the object dictionary's default
        raw = self._store.get(index, _EMPTY).get(subindex)
        if raw is None:
            raw = self.node.get_data(index, subindex)
        return int.from_bytes(raw, 'little', signed=signed)

    @property
    def mode(self) -> int:
        return self._int(objects.MODES_OF_OPERATION, signed=True)

    @property
    def nmt_operational(self) -> bool:
        return self.node.nmt.state == 'OPERATIONAL'

    def parse_pdos(self) -> None:
        """Decode the PDO communication and mapping parameters the master wrote."""
        def entries(map_index):
            out = []
            for sub in range(1, self._int(map_index, 0) + 1):
                raw = self._int(map_index, sub)
                out.append((raw >> 16, (raw >> 8) & 0xFF, raw & 0xFF))
            return out
        self.rpdo, self.tpdo = {}, []
        for n in range(4):
            cob = self._int(objects.RPDO_COMM + n, 1)
            if not cob & 0x80000000:
                self.rpdo[cob & 0x7FF] = entries(objects.RPDO_MAP + n)
            cob = self._int(objects.TPDO_COMM + n, 1)
            if not cob & 0x80000000:
                self.tpdo.append((cob & 0x7FF, self._int(objects.TPDO_COMM + n, 2),
                                  entries(objects.TPDO_MAP + n)))
        self._packers = [self._packer(mapped) for _c, _t, mapped in self.tpdo]
        self.pdo_dirty = False

    def receive_rpdo(self, cob_id: int, data: bytes) -> None:
        offset = 0
        for index, subindex, bits in self.rpdo.get(cob_id, ()):
            size = bits // 8
            self.node.set_data(index, subindex, bytes(data[offset:offset + size]))
            offset += size

    def tpdo_frames(self, sync_count: int) -> List[Tuple[int, bytes]]:
        frames = []
        for (cob_id, trans_type, mapped), packer in zip(self.tpdo, self._packers):
            if not 1 <= trans_type <= 240 or sync_count % trans_type:
                continue
            if packer is not None:       # live objects only: packed from the drive's state
                data = packer.pack(*[self._live(i) for i, _s, _b in mapped])
            else:
                data = b''.join(self.node.get_data(i, s)[:bits // 8] for i, s, bits in mapped)
            frames.append((cob_id, data))
        return frames

    def _live(self, index: int) -> int:
        if index == objects.STATUSWORD:
            return self.machine.statusword
        if index == objects.POSITION_ACTUAL:
            return self.position_counts
        if index == objects.VELOCITY_ACTUAL:
            return self.velocity_counts
        return self.torque_per_mille

    @staticmethod
    def _packer(mapped) -> Optional[struct.Struct]:
        """``struct`` of a TPDO that maps only live objects at their natural size, else None."""
        codes = []
        for index, subindex, bits in mapped:
            code = _LIVE_CODES.get(index)
            if code is None or subindex or struct.calcsize(code) * 8 != bits:
                return None
            codes.append(code)
        return struct.Struct('<' + ''.join(codes))

    # -- one SYNC -------------------------------------------------------------------------
    def on_sync(self) -> None:
        """Let the latched controlword act; set the torque applied until the next SYNC."""
        self.machine.tick()
        self.machine.apply(self._int(objects.CONTROLWORD))
        if self.machine.torque_enabled and self.mode == objects.MODE_CYCLIC_SYNC_TORQUE:
            limit = self._int(objects.MAX_TORQUE)
            target = self._int(objects.TARGET_TORQUE, signed=True)
            self.torque_per_mille = max(-limit, min(limit, target))
        else:
            self.torque_per_mille = 0

    @property
    def force_N(self) -> float:
        """[N] force this drive applies until the next SYNC."""
        return self.axis.force_from_drive(self.torque_per_mille)

    def measure(self, position_m: float, velocity_m_s: float) -> None:
        self.position_counts = self.offset_counts + self.axis.position_to_drive(position_m)
        self.velocity_counts = self.axis.velocity_to_drive(velocity_m_s)

    def inject_fault(self, error_code: int = INJECTED_ERROR_CODE) -> None:
        self.error_code = error_code
        self.machine.raise_fault()

    # -- master-loss watchdog (0x1016 / 0x6007) ------------------------------------------------
    def consumer_heartbeat(self) -> Tuple[int, float]:
        """``(producer node id, consumer time [s])`` from 0x1016 sub 1; time 0 = off."""
        raw = self._int(objects.CONSUMER_HEARTBEAT, 1)
        return (raw >> 16) & 0x7F, (raw & 0xFFFF) * 1e-3

    def on_connection_lost(self) -> Optional[str]:
        """React to a lost master as 0x6007 says; returns what was done (None: nothing)."""
        if self.machine.state is not DriveState.OPERATION_ENABLED:
            return None
        option = self._int(objects.ABORT_CONNECTION_OPTION, signed=True)
        if option == objects.ABORT_NO_ACTION:
            return None
        self.error_code = objects.HEARTBEAT_ERROR_CODE
        if option == objects.ABORT_FAULT:
            self.machine.raise_fault()
            what = 'fault'
        elif option == objects.ABORT_DISABLE_VOLTAGE:
            self.machine.apply(CW_DISABLE_VOLTAGE)
            what = 'disable voltage'
        else:
            self.machine.apply(CW_QUICK_STOP)
            what = 'quick stop'
        # the master is gone: what it last wrote must not re-enable the drive
        self.node.set_data(objects.CONTROLWORD, 0, CW_QUICK_STOP.to_bytes(2, 'little'))
        self.torque_per_mille = 0
        return what + ', torque 0'


class FreeTimePlant:
    """The simulated plant stepped in :data:`SUBSTEP_S` substeps (DriveClock.FREE).

    ``integrate(r, u1, u2, d)`` moves ``plant`` (its state ``x`` is the one integrated) by
    ``r`` substeps of ``h = dt / substeps`` with the inputs held (ZOH). For the two-mass model
    (a :class:`~hfd_control.core.plant.TwoMassPlant` exactly) the ``r``-substep maps
    ``[A_r | B_r]`` are composed once (``A_{r+1} = A_h A_r``, ``B_{r+1} = A_h B_r + B_h``): one
    product per call whatever ``r``; ``A_S, B_S`` equal the plant's own ZOH step. Another plant
    (:class:`~hfd_control.core.machine.MachinePlant`: Coulomb friction, decided per step) is
    stepped ``r`` times at ``h``.
    """

    def __init__(self, plant):
        from hfd_control.core.machine import MachinePlant
        from hfd_control.core.plant import TwoMassPlant
        self.plant = plant
        self.substeps = max(1, int(round(plant.dt / SUBSTEP_S)))
        self.h = plant.dt / self.substeps
        self._maps = None
        self._fine = None
        if type(plant) is TwoMassPlant:
            step = TwoMassPlant(plant.params, self.h)._M
            n = step.shape[0]
            a_h, b_h = step[:, :n], step[:, n:]
            maps, a, b = [None], np.eye(n), np.zeros_like(b_h)
            for _ in range(self.substeps):
                a, b = a_h @ a, a_h @ b + b_h
                maps.append(np.hstack([a, b]))
            self._maps = maps
            self._xu = np.zeros(n + 3)
        elif isinstance(plant, MachinePlant):
            self._fine = MachinePlant(plant.machine, self.h)
        else:
            raise TypeError(f'DriveClock.FREE needs a TwoMassPlant or a MachinePlant, got '
                            f'{type(plant).__name__}')

    def integrate(self, r: int, u1: float, u2: float, d: float) -> None:
        plant = self.plant
        if self._maps is not None:
            xu = self._xu
            n = len(plant.x)
            xu[:n] = plant.x
            xu[n:] = (u1, u2, d)
            plant.x = self._maps[r] @ xu
            return
        fine = self._fine
        fine.x = plant.x
        for _ in range(r):
            fine.update(u1, u2, d)
        plant.x = fine.x
        plant.friction = fine.friction


class SimulatedDrivePair:
    """Screw drive + linear motor slaves on one bus, moving one :class:`TwoMassPlant`.

    ``disturbance[n]`` [N] acts on the table at sample ``n`` (zero if None). With a
    disturbance array the simulated run ends after ``len(disturbance)`` samples: the plant then
    holds its state (the lock-step runner reads exactly that many samples).
    """

    def __init__(self, config: Cia402Config, plant, disturbance: Optional[Sequence[float]] = None,
                 interface: str = 'virtual', channel: Optional[str] = None,
                 initial_counts: Tuple[int, int] = (123456, -654321),
                 clock: DriveClock = DriveClock.SYNC):
        self.config = config
        self.clock = DriveClock(clock)
        self.plant = plant
        self.disturbance = None if disturbance is None else np.asarray(disturbance, float)
        self.interface = interface
        self.channel = channel or config.bus.channel
        self.drives = [SimulatedDrive(config.screw_drive, initial_counts[0]),
                       SimulatedDrive(config.linear_motor, initial_counts[1])]
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # [s] bounds the wait of disconnect()
        self.n = 0                      # samples integrated since both drives were enabled
        self.running = False
        self.sync_count = 0
        self.forces_N: List[Tuple[float, float]] = []   # force applied over each sample n
        self.lock = threading.Lock()
        self.record = True
        self._last_z = (0.0, 0.0, 0.0, 0.0)
        self.heartbeats: Dict[int, float] = {}      # producer id -> last heartbeat [s]
        self._lost: Dict[str, bool] = {}             # drive name -> reacted to this loss
        self.events: List[DriveEvent] = []
        self.ticks = 0
        self._t0 = 0.0                  # [s] CLOCK_MONOTONIC of sample 0 (DriveClock.FREE)
        self._m = 0                     # substeps integrated since t0 (DriveClock.FREE)
        self._free = FreeTimePlant(plant) if self.clock is DriveClock.FREE else None
        #: DriveClock.FREE, when not None: per SYNC after the run started, its CLOCK_MONOTONIC
        #: time [s] and the samples integrated by then (``n``), appended (sim_drives --trace)
        self.sync_trace: Optional[array] = None

    def start(self, notifier: bool = True) -> 'SimulatedDrivePair':
        """Open the bus and boot the drives. ``notifier`` False: no python-can notifier
        thread; the caller feeds received frames to :meth:`dispatch` (one thread)."""
        self.network.bus = open_bus(self.interface, self.channel, self.config.bus.bitrate)
        if notifier:
            self.network.connect()
        own = {d.node.id for d in self.drives}
        for node_id in range(1, 128):
            if node_id not in own:
                self.network.subscribe(0x700 + node_id, self._on_heartbeat)
        for drive in self.drives:
            self.network.add_node(drive.node)
            drive.node.nmt.send_command(0x81)     # boot-up message (0x700 + id)
            drive.node.nmt.send_command(0x80)     # → pre-operational
            drive.machine.tick()                  # not ready → switch on disabled
            for n in range(4):
                self.network.subscribe(0x200 + 0x100 * n + drive.node.id, self._on_rpdo)
        self.network.subscribe(0x80, self._on_sync)
        return self

    def stop(self) -> None:
        self.network.disconnect()

    def dispatch(self, msg) -> None:
        """Hand one received frame to the CANopen stack (``start(notifier=False)``)."""
        self.network.notify(msg.arbitration_id, msg.data, msg.timestamp)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    def drive(self, name: str) -> SimulatedDrive:
        return {d.axis.name: d for d in self.drives}[name]

    def inject_fault(self, name: str, error_code: int = INJECTED_ERROR_CODE) -> None:
        """Make drive ``name`` enter its fault reaction at the next SYNC (as an over-current)."""
        with self.lock:
            self.drive(name).inject_fault(error_code)

    # -- the drives' own clock (DriveClock.FREE) -----------------------------------------------
    def tick(self, now: Optional[float] = None) -> None:
        """The drives' own clock: the master-loss watchdog, then the plant up to ``now``
        with the torque last set (ZOH), as a drive that keeps its target between SYNCs."""
        now = time.monotonic() if now is None else now
        with self.lock:
            self.ticks += 1
            self._watch_master(now)
            self._advance(now)

    def start_run(self, now: float) -> None:
        """Start the run's clock at ``now`` (t0) if both drives are enabled (FREE: the
        master's first cycle SYNC calls it; a test may)."""
        if not self.running and all(dr.machine.torque_enabled for dr in self.drives):
            self.running = True
            self._t0 = now
            self._m = 0

    def _advance(self, now: float) -> None:
        """Integrate the plant up to ``now`` in physical time (DriveClock.FREE): sample n spans
        ``[t0 + n dt, t0 + (n+1) dt)`` of CLOCK_MONOTONIC (the cut record's d[n] acts over
        it), integrated in :data:`SUBSTEP_S` steps with the torque last set, to the substep
        nearest ``now``. The plant runs in real time whether or not SYNCs come; a SYNC, late or
        early, samples it at its own instant (as a real drive's encoder latch on SYNC)."""
        if not self.running:
            return
        free, d = self._free, self.disturbance
        sub = free.substeps
        f1, f2 = self.drives[0].force_N, self.drives[1].force_N
        # the cut needs the feed: with a drive out of operation (quick stop, fault) the
        # cutting force ends (else the record would push the stopped table on)
        cutting = d is not None and all(dr.machine.torque_enabled for dr in self.drives)
        target = int((now - self._t0) / free.h + 0.5)
        while self._m < target and (d is None or self.n < len(d)):
            r = min(target - self._m, sub - self._m % sub)      # up to the sample's end
            free.integrate(r, f1, f2, float(d[self.n]) if cutting else 0.0)
            self._m += r
            if self._m % sub == 0:
                if self.record:
                    self.forces_N.append((f1, f2))
                self.n += 1
        if d is None or self.n < len(d):
            self._last_z = self.plant.output()

    def _on_heartbeat(self, can_id, data, timestamp) -> None:
        self.heartbeats[can_id & 0x7F] = time.monotonic()

    def _watch_master(self, now: float) -> None:
        for drive in self.drives:
            producer, timeout_s = drive.consumer_heartbeat()
            last = self.heartbeats.get(producer)
            if timeout_s <= 0 or last is None:
                continue                        # off, or monitoring not started yet
            name = drive.axis.name
            if now - last <= timeout_s:
                self._lost[name] = False
                continue
            if self._lost.get(name):
                continue
            self._lost[name] = True
            what = drive.on_connection_lost()
            if what is not None:
                v = self._last_z[2] if drive is self.drives[0] else self._last_z[3]
                self.events.append(DriveEvent(
                    now, name, f'heartbeat of node {producer} lost for {timeout_s * 1e3:g} ms: '
                    f'{what}', v, last))

    # -- bus callbacks (canopen notifier thread) ---------------------------------------------
    def _on_rpdo(self, can_id, data, timestamp) -> None:
        for drive in self.drives:
            if not drive.nmt_operational:
                continue
            if drive.pdo_dirty:
                drive.parse_pdos()
            if can_id in drive.rpdo:
                drive.receive_rpdo(can_id, data)

    def _on_sync(self, can_id, data, timestamp) -> None:
        with self.lock:
            active = [d for d in self.drives if d.nmt_operational]
            if not active:
                return
            self.sync_count += 1
            if self.clock is DriveClock.FREE:
                # the past sample ran with the torque held; the new target acts from now on
                now = time.monotonic()
                self._advance(now)
            # the run (the plant's clock, the scenario's cutting record) starts with the first
            # SYNC that finds both drives already enabled: the master's first cycle. The one
            # that enables them gives the master its sample 0, and the master's cycle may start
            # long after it (it waits for the graph's first answer: 0.55 s measured); a clock
            # started at enable would play the record that much ahead of the master's samples
            was_enabled = all(dr.machine.torque_enabled for dr in self.drives)
            for drive in active:
                if drive.pdo_dirty:
                    drive.parse_pdos()
                drive.on_sync()
            if self.clock is DriveClock.FREE:
                if was_enabled:
                    self.start_run(now)
                if self.sync_trace is not None and self.running:
                    self.sync_trace.extend((now, float(self.n)))
                z1, z2, dz1, dz2 = self._last_z
                self.drives[0].measure(z1, dz1)
                self.drives[1].measure(z2, dz2)
                frames = [f for drive in active for f in drive.tpdo_frames(self.sync_count)]
                self._send(frames)
                return
            f1, f2 = self.drives[0].force_N, self.drives[1].force_N
            d = self.disturbance
            if self.running and (d is None or self.n < len(d)):
                self.plant.update(f1, f2, 0.0 if d is None else float(d[self.n]))
                if self.record:
                    self.forces_N.append((f1, f2))
                self.n += 1
            elif not self.running and all(dr.machine.torque_enabled for dr in self.drives):
                self.running = True
            if d is not None and self.n >= len(d):
                z1, z2, dz1, dz2 = self._last_z
            else:
                z1, z2, dz1, dz2 = self._last_z = self.plant.output()
            self.drives[0].measure(z1, dz1)
            self.drives[1].measure(z2, dz2)
            frames = [f for drive in active for f in drive.tpdo_frames(self.sync_count)]
        self._send(frames)

    def _send(self, frames) -> None:
        """The TPDOs answering one SYNC: one datagram where the bus batches (hfd_udp)."""
        bus = self.network.bus
        if hasattr(bus, 'send_frames'):
            bus.send_frames(frames)
            return
        for cob_id, payload in frames:
            self.network.send_message(cob_id, payload)
