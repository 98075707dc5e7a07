"""A python-can bus between processes over UDP on 127.0.0.1 only (interface ``hfd_udp``).

Why not python-can's ``udp_multicast``: it joins its group with ``INADDR_ANY`` and sends with
hop limit 1 through the interface of the default route (here ``eth0``; ``lo`` has no MULTICAST
flag), so its frames leave the machine onto the local network segment. CAN between the driver
and the simulated drives must stay on this machine, so this bus uses unicast datagrams to
127.0.0.1 only (the address is fixed in the code, not configurable).

A *segment* is ``SLOTS`` consecutive UDP ports starting at the channel's port (``'47000'``):
each bus binds the first free slot port, so up to ``SLOTS`` processes (driver, drives, a
monitor) share one broadcast medium as on a CAN wire. A bus sends every frame to the slots it
knows to be open: on opening it sends a 1-byte *hello* to every other slot; a bus that receives
a hello (or any frame) from a slot it did not know adds it and answers with its own hello. So a
frame costs one ``sendto`` per other participant, not per slot. :meth:`LoopbackUdpBus.send_batch`
puts several frames (the RPDOs and the SYNC of a cycle; the TPDOs answering a SYNC) in one
datagram, received in order as separate frames: in this VM a datagram that wakes a sleeping
receiver costs ~50 µs of the sender's time, a frame in it ~1 µs. A frame is 16 bytes:
arbitration id + flags (``<I``: bit 31 extended, bit 30 remote), DLC, 3 bytes padding, 8 data
bytes. As on CAN, a bus does not receive its own frames.

``socketcan`` with ``vcan`` is the other cross-process choice where the kernel has it (this
container has no ``can``/``vcan`` module: see docs/real_drives.md).
"""
from __future__ import annotations

import errno
import select
import socket
import struct
import time
from typing import List, Optional, Tuple

import can

from .errors import BusError

INTERFACE = 'hfd_udp'
HOST = '127.0.0.1'          # loopback only: never another address
SLOTS = 4                   # processes per segment
_FRAME = struct.Struct('<IB3x8s')
_EXTENDED = 1 << 31
_REMOTE = 1 << 30
_HELLO = b'H'
_MAX_DATAGRAM = 64 * 16
HELLO_WAIT_S = 0.05         # [s] an opening bus waits this long for the others' hellos


def parse_channel(channel) -> int:
    """The segment's first UDP port from ``channel`` ('47000' or 47000), 1024..65535-SLOTS."""
    try:
        port = int(str(channel).strip())
    except ValueError:
        raise BusError(f"{INTERFACE} channel must be a UDP port number (e.g. '47000'), "
                       f'got {channel!r}') from None
    if not 1024 <= port <= 65535 - SLOTS:
        raise BusError(f'{INTERFACE} channel must be a port 1024..{65535 - SLOTS}, got {port}')
    return port


class LoopbackUdpBus(can.BusABC):
    """python-can bus over UDP datagrams on 127.0.0.1 (see the module docstring)."""

    def __init__(self, channel='47000', **kwargs):
        self._base = parse_channel(channel)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.slot = -1
        for slot in range(SLOTS):
            try:
                self._sock.bind((HOST, self._base + slot))
            except OSError as exc:
                if exc.errno != errno.EADDRINUSE:
                    self._sock.close()
                    raise
                continue
            self.slot = slot
            break
        if self.slot < 0:
            self._sock.close()
            raise BusError(f'{INTERFACE} segment {self._base}: all {SLOTS} slot ports '
                           f'{self._base}..{self._base + SLOTS - 1} on {HOST} are taken')
        self._slots = {(HOST, self._base + s) for s in range(SLOTS) if s != self.slot}
        self._peers: List[Tuple[str, int]] = []
        self._sock.setblocking(False)
        self._backlog: List[bytes] = []
        for peer in sorted(self._slots):
            self._sendto(_HELLO, peer)
        self._await_hellos(HELLO_WAIT_S)
        self.channel_info = f'{INTERFACE} {HOST}:{self._base} slot {self.slot}'
        super().__init__(channel=channel, **kwargs)

    def _await_hellos(self, wait_s: float) -> None:
        """Learn the participants already on the segment before the first send (a frame sent
        to nobody is lost); frames that come meanwhile are kept for :meth:`recv`."""
        end = time.monotonic() + wait_s
        while True:
            left = end - time.monotonic()
            if left <= 0 or not select.select([self._sock], [], [], left)[0]:
                return
            try:
                data, peer = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, ConnectionRefusedError):
                continue
            self._learn(peer)
            self._keep(data)

    def fileno(self) -> int:
        return self._sock.fileno()

    def encode(self, msg: can.Message) -> bytes:
        head = msg.arbitration_id | (_EXTENDED if msg.is_extended_id else 0) | \
            (_REMOTE if msg.is_remote_frame else 0)
        return _FRAME.pack(head, msg.dlc, bytes(msg.data))

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        self.send_raw(self.encode(msg))

    def _sendto(self, frame: bytes, peer) -> None:
        try:
            self._sock.sendto(frame, peer)
        except (ConnectionRefusedError, BlockingIOError):   # empty slot / full buffer (as a
            pass                                            # CAN frame lost on the wire)

    def send_batch(self, msgs) -> None:
        """Send ``msgs`` in one datagram (at most 64 frames); received as separate frames, in
        order, as if sent one after the other."""
        self.send_raw(b''.join(self.encode(msg) for msg in msgs))

    def send_frames(self, frames) -> None:
        """``[(11-bit id, data)]`` in one datagram, without building ``can.Message`` objects."""
        pack = _FRAME.pack
        self.send_raw(b''.join(pack(cob, len(data), data) for cob, data in frames))

    def send_raw(self, frame: bytes) -> None:
        """Send one encoded frame (:meth:`encode`) to every known participant."""
        for peer in self._peers:
            self._sendto(frame, peer)

    def _learn(self, peer) -> None:
        if peer in self._slots and peer not in self._peers:
            self._peers.append(peer)
            self._sendto(_HELLO, peer)

    def _recv_internal(self, timeout: Optional[float]):
        end = None
        if self._backlog:
            return self._decode(self._backlog.pop(0)), False
        while True:
            try:
                data, peer = self._sock.recvfrom(_MAX_DATAGRAM)
            except (BlockingIOError, ConnectionRefusedError):
                if timeout == 0:
                    return None, False
                if end is None:
                    end = None if timeout is None else time.monotonic() + timeout
                left = None if end is None else end - time.monotonic()
                if left is not None and left <= 0:
                    return None, False
                ready, _, _ = select.select([self._sock], [], [], left)
                if not ready:
                    return None, False
                continue
            if peer not in self._peers:
                self._learn(peer)
            if len(data) == _FRAME.size:
                return self._decode(data), False
            if len(data) > _FRAME.size:
                self._keep(data[_FRAME.size:])
                return self._decode(data[:_FRAME.size]), False

    def _keep(self, data: bytes) -> None:
        """Frames of a datagram to hand out by later :meth:`recv` calls (a hello has none)."""
        size = _FRAME.size
        for i in range(0, len(data) - size + 1, size):
            self._backlog.append(data[i:i + size])

    def _decode(self, data: bytes) -> can.Message:
        head, dlc, payload = _FRAME.unpack(data)
        msg = can.Message(timestamp=time.time(), arbitration_id=head & 0x1FFFFFFF,
                          is_extended_id=bool(head & _EXTENDED),
                          is_remote_frame=bool(head & _REMOTE), dlc=dlc,
                          data=payload[:dlc], channel=self.channel_info)
        return msg

    def shutdown(self) -> None:
        super().shutdown()
        self._sock.close()


def free_segment(start: int = 47200, span: int = 400) -> int:
    """A first port ``>= start`` whose ``SLOTS`` ports are all free on 127.0.0.1 now (for a
    runner that starts the drives' process; another process may still take it later)."""
    for base in range(start, start + span, SLOTS):
        socks = []
        try:
            for slot in range(SLOTS):
                sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
                socks.append(sock)
                sock.bind((HOST, base + slot))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise BusError(f'no free {INTERFACE} segment of {SLOTS} ports in {start}..{start + span}')


def open_bus(interface: str, channel, bitrate: Optional[int] = None) -> can.BusABC:
    """A python-can bus: :class:`LoopbackUdpBus` for ``hfd_udp``, else ``can.Bus``."""
    if interface == INTERFACE:
        return LoopbackUdpBus(channel)
    kw = dict(interface=interface, channel=channel)
    if bitrate and interface not in ('virtual', 'socketcan'):
        kw['bitrate'] = bitrate
    return can.Bus(**kw)
