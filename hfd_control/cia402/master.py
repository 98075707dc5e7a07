"""CANopen master for the two CiA 402 drives of the HFD (ROS-free; canopen + python-can).

Start-up (:meth:`Cia402Master.configure`), per drive, in NMT pre-operational:

1. SDO: device type 0x1000 must be a CiA 402 drive; motor rated torque 0x6076 must equal the
   units file (else the force scaling would be wrong: refuse to run);
2. SDO: modes of operation 0x6060 = 10 (cyclic synchronous torque), max torque 0x6072 from the
   force limit, communication cycle period 0x1006 and interpolation time period 0x60C2;
3. PDO mapping (CiA 301 sequence via :meth:`canopen.pdo.PdoMap.save`): RPDO1 = controlword
   0x6040 + target torque 0x6071; TPDO1 = statusword 0x6041 + position actual 0x6064; TPDO2 =
   velocity actual 0x606C + torque actual 0x6077; all synchronous (transmission type 1);
4. master-loss watchdog: consumer heartbeat 0x1016 sub 1 = ``master_node_id << 16 |
   consumer_heartbeat_ms`` and abort connection option code 0x6007 (``bus`` section of the
   units file; default 3 = quick stop); the master then produces its own heartbeat (COB-ID
   0x700 + ``master_node_id``, state operational, every ``master_heartbeat_ms``) on a python-can
   periodic task, so a drive stops by itself when this process dies;
5. NMT start (operational).

One cycle (:meth:`Cia402Master.exchange`): send RPDO1 of every drive, send SYNC, wait (bounded)
for TPDO1 and TPDO2 of every drive. The SYNC is produced here, so the driver owns the cycle.
The cycle allocates no CAN message: the RPDO and SYNC frames are built once and their data
rewritten in place. In the free-running cycle (:meth:`Cia402Master.receive_in_cycle`) the
cycle reads the bus itself (python-can's notifier thread is stopped): the TPDOs are taken
raw (canopen's own PDO decoding, ~20 % of the driver's samples in a py-spy profile, is
unsubscribed), anything else is handed to the canopen network.
"""
from __future__ import annotations

import logging
import threading
import time
from typing import Dict, List, NamedTuple, Optional, Sequence, Tuple

import can
import canopen

from . import od as objects
from .errors import BusError
from .udp_bus import open_bus
from .units import Cia402Config

logger = logging.getLogger(__name__)


def interpolation_period(period_us: int) -> Tuple[int, int]:
    """0x60C2 ``(value, exponent)`` with ``value · 10^exponent s`` = the cycle, value ≤ 255."""
    exponent, value = -6, int(period_us)
    while value > 255 and value % 10 == 0:
        value //= 10
        exponent += 1
    if value > 255:
        raise BusError(f'cycle period {period_us} us cannot be coded in 0x60C2')
    return value, exponent


class DriveFeedback(NamedTuple):
    """Raw TPDO contents of one drive for one SYNC, in drive units."""

    statusword: int
    position: int            # 0x6064 [counts]
    velocity: int            # 0x606C [counts/s]
    torque: int              # 0x6077 [per mille]


def _map_pdo(pdo_map, entries, trans_type: int) -> None:
    pdo_map.clear()
    for index, subindex, _bits in entries:
        pdo_map.add_variable(index, subindex)
    pdo_map.trans_type = trans_type
    pdo_map.enabled = True


class Cia402Master:
    """Owns the ``canopen.Network`` and one ``RemoteNode`` per axis."""

    def __init__(self, config: Cia402Config, interface: Optional[str] = None,
                 channel: Optional[str] = None, rate_hz: float = 1000.0):
        self.config = config
        self.interface = interface or config.bus.interface
        self.channel = channel or config.bus.channel
        self.rate_hz = float(rate_hz)
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05      # [s] bounds the wait of disconnect()
        self.nodes: List[canopen.RemoteNode] = []
        self._pending: Dict[int, bytes] = {}
        self._expected = 0
        self._cond = threading.Condition()
        self._direct = False
        self._cycle_msgs: List[can.Message] = []
        self._batch = None
        self._tpdo_ids: frozenset = frozenset()
        self._rpdo = []
        self._rpdo_msgs: List[can.Message] = []
        self._sync_msg = can.Message(arbitration_id=0x80, is_extended_id=False, dlc=0)
        self._keys: List[Tuple[int, int]] = []
        self._heartbeat = None
        self.connected = False

    # -- start-up ---------------------------------------------------------------------------
    def connect(self) -> None:
        self.network.bus = open_bus(self.interface, self.channel, self.config.bus.bitrate)
        self.network.connect()
        self.connected = True
        eds = self.config.bus.eds_file
        for axis in self.config.axes:
            dictionary = eds if eds else objects.build_object_dictionary()
            node = canopen.RemoteNode(axis.node_id, dictionary)
            node.sdo.RESPONSE_TIMEOUT = self.config.bus.sdo_timeout_s
            self.network.add_node(node)
            self.nodes.append(node)

    def _sdo_write(self, node, index: int, value: int) -> None:
        try:
            node.sdo[index].raw = value
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BusError(f'node {node.id}: SDO write 0x{index:04X} = {value} '
                           f'failed: {exc}') from None

    def _sdo_read(self, node, index: int) -> int:
        try:
            return node.sdo[index].raw
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BusError(f'node {node.id}: SDO read 0x{index:04X} failed: {exc}') from None

    def configure(self) -> None:
        """NMT pre-operational → SDO checks and settings → PDO mapping → NMT operational."""
        if not self.connected:
            self.connect()
        self.network.nmt.state = 'PRE-OPERATIONAL'
        period_us = int(round(1e6 / self.rate_hz))
        for axis, node in zip(self.config.axes, self.nodes):
            device_type = self._sdo_read(node, objects.DEVICE_TYPE)
            if device_type & 0xFFFF != 402:
                raise BusError(f'node {node.id} ({axis.name}): device type 0x{device_type:08X} '
                               f'is not a CiA 402 drive (low word must be 402)')
            rated = self._sdo_read(node, objects.MOTOR_RATED_TORQUE)
            if rated != axis.rated_drive_units:
                raise BusError(f'node {node.id} ({axis.name}): motor rated torque 0x6076 = '
                               f'{rated} but the units file says {axis.rated_drive_units}; '
                               f'fix config/cia402.yaml (rated_*) before enabling')
            self._sdo_write(node, objects.MODES_OF_OPERATION,
                            objects.MODE_CYCLIC_SYNC_TORQUE)
            self._sdo_write(node, objects.MAX_TORQUE, axis.max_torque_per_mille)
            self._sdo_write(node, objects.COMM_CYCLE_PERIOD, period_us)
            self._sdo_write(node, objects.PRODUCER_HEARTBEAT, self.config.bus.heartbeat_ms)
            value, exponent = interpolation_period(period_us)
            ip = node.sdo[objects.INTERPOLATION_TIME_PERIOD]
            try:
                ip[1].raw, ip[2].raw = value, exponent
            except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
                # optional in cyclic synchronous torque mode on many drives
                logger.warning('node %d: 0x60C2 not written (%s)', node.id, exc)
            self._configure_pdos(node)
            self._configure_watchdog(node)
        self._expected = 2 * len(self.nodes)
        self._start_heartbeat()
        self.network.nmt.state = 'OPERATIONAL'
        self._tpdo_ids = frozenset(cob for _, cob in self._keys)
        self._cycle_msgs = self._rpdo_msgs + [self._sync_msg]
        self._batch = getattr(self.network.bus, 'send_batch', None)

    def receive_in_cycle(self) -> None:
        """From now on the cycle reads the bus itself (the free-running cycle thread calls
        this): python-can's notifier thread is stopped (its hand-off to the waiting cycle cost
        two GIL switches per cycle); frames that are not TPDOs of this cycle (EMCY,
        heartbeats, NMT) still go to the canopen network. SDO transfers need the notifier:
        none after this (a new :meth:`configure` starts a fresh network)."""
        notifier = self.network.notifier
        if notifier is not None:
            notifier.stop(1.0)
            self.network.notifier = None
        self._direct = True

    def _on_tpdo(self, can_id, data, timestamp) -> None:
        with self._cond:
            self._pending[can_id] = data
            if len(self._pending) >= self._expected:
                self._cond.notify_all()

    def _complete(self) -> bool:
        return len(self._pending) >= self._expected

    def _configure_watchdog(self, node) -> None:
        """0x1016 (consume the master's heartbeat) and 0x6007 (what to do when it stops)."""
        bus = self.config.bus
        if not bus.master_heartbeat_ms:
            return
        value = (bus.master_node_id << 16) | bus.consumer_heartbeat_ms
        try:
            node.sdo[objects.CONSUMER_HEARTBEAT][1].raw = value
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BusError(f'node {node.id}: SDO write 0x1016 sub 1 = 0x{value:08X} failed: '
                           f'{exc}') from None
        self._sdo_write(node, objects.ABORT_CONNECTION_OPTION, bus.abort_connection_option)

    def _start_heartbeat(self) -> None:
        bus = self.config.bus
        if not bus.master_heartbeat_ms or self._heartbeat is not None:
            return
        # NMT state byte 0x05 = operational (CiA 301 heartbeat protocol)
        self._heartbeat = self.network.send_periodic(0x700 + bus.master_node_id, b'\x05',
                                                     bus.master_heartbeat_ms * 1e-3)

    def _configure_pdos(self, node) -> None:
        try:
            node.rpdo.read()
            node.tpdo.read()
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BusError(f'node {node.id}: reading the PDO configuration failed: {exc}') \
                from None
        for n in (2, 3, 4):
            node.rpdo[n].enabled = False
        for n in (3, 4):
            node.tpdo[n].enabled = False
        _map_pdo(node.rpdo[1], objects.RPDO1_OBJECTS, objects.SYNC_TRANSMISSION_TYPE)
        _map_pdo(node.tpdo[1], objects.TPDO1_OBJECTS, objects.SYNC_TRANSMISSION_TYPE)
        _map_pdo(node.tpdo[2], objects.TPDO2_OBJECTS, objects.SYNC_TRANSMISSION_TYPE)
        for pdo_map, base in ((node.rpdo[1], 0x200), (node.tpdo[1], 0x180),
                              (node.tpdo[2], 0x280)):
            pdo_map.cob_id = base + node.id
        try:
            node.rpdo.save()
            node.tpdo.save()
        except (canopen.SdoCommunicationError, canopen.SdoAbortedError) as exc:
            raise BusError(f'node {node.id}: writing the PDO mapping failed: {exc}') from None
        for tpdo_no in (1, 2):
            pdo_map = node.tpdo[tpdo_no]
            self.network.unsubscribe(pdo_map.cob_id, pdo_map.on_message)
            self.network.subscribe(pdo_map.cob_id, self._on_tpdo)
            self._keys.append((node.id, pdo_map.cob_id))
        self._rpdo.append(node.rpdo[1])
        self._rpdo_msgs.append(can.Message(arbitration_id=node.rpdo[1].cob_id,
                                           is_extended_id=False, data=bytearray(4)))

    # -- cycle ------------------------------------------------------------------------------
    def exchange(self, controlwords: Sequence[int], torques: Sequence[int],
                 timeout_s: Optional[float] = None) -> Optional[List[DriveFeedback]]:
        """RPDO1 to every drive, SYNC, then the TPDOs answering it (None on timeout).

        ``timeout_s`` [s] wall time to wait for the TPDOs; default ``bus.tpdo_timeout_s``.
        A TPDO that arrives after its cycle timed out is taken for the next cycle's (TPDOs
        carry no SYNC counter): keep the timeout well above the bus round trip."""
        if not self._direct:
            with self._cond:
                self._pending.clear()
        self.send(controlwords, torques)          # RPDOs + SYNC (one datagram on hfd_udp)
        if not self._direct:
            return self._wait_notified(timeout_s)
        return self.collect(timeout_s or self.config.bus.tpdo_timeout_s)

    def send(self, controlwords: Sequence[int], torques: Sequence[int]) -> None:
        """The write half of a cycle (free-running, :meth:`receive_in_cycle`): RPDO1 to every
        drive and the SYNC, without waiting. The drives answer that SYNC with their TPDOs
        while the cycle sleeps; :meth:`collect` at the next cycle's start takes them (a
        CANopen master does not block its cycle on the drives' reply)."""
        for msg, cw, torque in zip(self._rpdo_msgs, controlwords, torques):
            data = msg.data
            data[0:2] = (int(cw) & 0xFFFF).to_bytes(2, 'little')
            data[2:4] = int(torque).to_bytes(2, 'little', signed=True)
        if self._batch is not None:
            self._batch(self._cycle_msgs)         # RPDOs + SYNC in one datagram (hfd_udp)
        else:
            for msg in self._cycle_msgs:
                self.network.bus.send(msg)

    def collect(self, timeout_s: float) -> Optional[List[DriveFeedback]]:
        """The read half of a cycle: the TPDOs that answered the last :meth:`send`'s SYNC
        (already in the socket buffer when the drives answer within the period; waits at most
        ``timeout_s`` [s] for the missing ones; None if they did not come). Everything queued
        is read: the newest frame of each TPDO wins (one that came after its cycle's timeout
        is overwritten by the answer to the newer SYNC)."""
        pending = self._pending
        pending.clear()
        bus = self.network.bus
        tpdo_ids, expected, notify = self._tpdo_ids, self._expected, self.network.notify
        deadline = None
        while True:
            msg = bus.recv(0.0)
            if msg is None:
                if len(pending) >= expected:
                    return self._decode(pending)
                if deadline is None:
                    deadline = time.monotonic() + timeout_s
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                msg = bus.recv(left)
                if msg is None:
                    return None
            if msg.arbitration_id in tpdo_ids:
                pending[msg.arbitration_id] = msg.data
            else:
                notify(msg.arbitration_id, msg.data, msg.timestamp)

    def _wait_notified(self, timeout_s: Optional[float]) -> Optional[List[DriveFeedback]]:
        with self._cond:
            if not self._complete():
                ok = self._cond.wait_for(self._complete,
                                         timeout=timeout_s or self.config.bus.tpdo_timeout_s)
                if not ok:
                    return None
            return self._decode(self._pending)

    def _decode(self, frames) -> List[DriveFeedback]:
        out = []
        for node_id, cob in self._keys[::2]:
            t1, t2 = frames[cob], frames[cob + 0x100]
            out.append(DriveFeedback(
                statusword=int.from_bytes(t1[0:2], 'little'),
                position=int.from_bytes(t1[2:6], 'little', signed=True),
                velocity=int.from_bytes(t2[0:4], 'little', signed=True),
                torque=int.from_bytes(t2[4:6], 'little', signed=True)))
        return out

    def shutdown(self) -> None:
        """Disable voltage on every drive (best effort), NMT pre-operational, disconnect."""
        if not self.connected:
            return
        try:
            if self._rpdo:
                self.exchange([0] * len(self._rpdo), [0] * len(self._rpdo))
            self.network.nmt.state = 'PRE-OPERATIONAL'
        except Exception:  # noqa: BLE001 - the bus may already be gone
            pass
        if self._heartbeat is not None:
            self._heartbeat.stop()
            self._heartbeat = None
        self.network.disconnect()
        self.connected = False
        # a later configure() (lifecycle cleanup -> configure) starts from a fresh network
        self.network = canopen.Network()
        self.network.NOTIFIER_CYCLE = 0.05
        self.nodes, self._rpdo, self._expected = [], [], 0
        self._rpdo_msgs, self._keys, self._direct = [], [], False
