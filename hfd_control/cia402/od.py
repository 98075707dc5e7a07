"""CANopen object dictionary of a CiA 402 servo drive: the objects this package uses.

Indices follow CiA 301 (communication profile) and CiA 402 / IEC 61800-7-201 (drive profile).
:func:`build_object_dictionary` returns a ``canopen.ObjectDictionary`` holding only these
objects; it serves both the master (:class:`canopen.RemoteNode`) and the simulated drive
(:class:`canopen.LocalNode`), so no EDS file is needed. A real drive's EDS file can replace it
(``eds_file`` in ``config/cia402.yaml``): every index below is standard and present in it.
"""
from __future__ import annotations

from canopen import objectdictionary as odlib
from canopen.objectdictionary import (INTEGER8, INTEGER16, INTEGER32, UNSIGNED8, UNSIGNED16,
                                      UNSIGNED32)

# -- CiA 301 communication objects ---------------------------------------------------------
DEVICE_TYPE = 0x1000             # UNSIGNED32, 0x00020192 for a CiA 402 servo drive
ERROR_REGISTER = 0x1001          # UNSIGNED8
COB_ID_SYNC = 0x1005             # UNSIGNED32
COMM_CYCLE_PERIOD = 0x1006       # UNSIGNED32 [µs]
CONSUMER_HEARTBEAT = 0x1016      # ARRAY of UNSIGNED32: sub1 = producer id << 16 | time [ms]
PRODUCER_HEARTBEAT = 0x1017      # UNSIGNED16 [ms]
RPDO_COMM = 0x1400               # 0x1400..0x1403 RPDO communication parameter
RPDO_MAP = 0x1600                # 0x1600..0x1603 RPDO mapping parameter
TPDO_COMM = 0x1800               # 0x1800..0x1803 TPDO communication parameter
TPDO_MAP = 0x1A00                # 0x1A00..0x1A03 TPDO mapping parameter

# -- CiA 402 drive profile objects ---------------------------------------------------------
ABORT_CONNECTION_OPTION = 0x6007  # INTEGER16: reaction to a lost master (heartbeat, ...)
ERROR_CODE = 0x603F              # UNSIGNED16, last error (EMCY code)
CONTROLWORD = 0x6040             # UNSIGNED16
STATUSWORD = 0x6041              # UNSIGNED16
QUICK_STOP_OPTION = 0x605A       # INTEGER16
MODES_OF_OPERATION = 0x6060      # INTEGER8
MODES_OF_OPERATION_DISPLAY = 0x6061  # INTEGER8
POSITION_ACTUAL = 0x6064         # INTEGER32 [position units = encoder counts here]
VELOCITY_ACTUAL = 0x606C         # INTEGER32 [velocity units = counts/s here]
TARGET_TORQUE = 0x6071           # INTEGER16 [per mille of 0x6076]
MAX_TORQUE = 0x6072              # UNSIGNED16 [per mille of 0x6076]
MOTOR_RATED_TORQUE = 0x6076      # UNSIGNED32 [mN m], [mN] for a linear motor
TORQUE_ACTUAL = 0x6077           # INTEGER16 [per mille of 0x6076]
INTERPOLATION_TIME_PERIOD = 0x60C2  # RECORD: sub1 UNSIGNED8 value, sub2 INTEGER8 exponent [s]

#: 0x6007 values (CiA 402): what a drive in *operation enabled* does when the connection to the
#: master is lost (here: its heartbeat, watched through 0x1016).
ABORT_NO_ACTION = 0
ABORT_FAULT = 1                  # fault signal: fault reaction, then *fault*
ABORT_DISABLE_VOLTAGE = 2        # controlword "disable voltage": power stage off
ABORT_QUICK_STOP = 3             # controlword "quick stop": torque 0, quick stop active
ABORT_OPTIONS = (ABORT_NO_ACTION, ABORT_FAULT, ABORT_DISABLE_VOLTAGE, ABORT_QUICK_STOP)
HEARTBEAT_ERROR_CODE = 0x8130    # EMCY / 0x603F code "life guard error or heartbeat error"

MODE_CYCLIC_SYNC_TORQUE = 10     # 0x6060 value of cyclic synchronous torque mode (CST)
DEVICE_TYPE_SERVO = 0x00020192   # 0x1000: profile 402, servo drive

#: PDO layout used by the driver (CANopen frames carry at most 64 bits):
#: RPDO1 = controlword + target torque; TPDO1 = statusword + position actual;
#: TPDO2 = velocity actual + torque actual. All TPDOs are synchronous (transmission type 1).
RPDO1_OBJECTS = ((CONTROLWORD, 0, 16), (TARGET_TORQUE, 0, 16))
TPDO1_OBJECTS = ((STATUSWORD, 0, 16), (POSITION_ACTUAL, 0, 32))
TPDO2_OBJECTS = ((VELOCITY_ACTUAL, 0, 32), (TORQUE_ACTUAL, 0, 16))
SYNC_TRANSMISSION_TYPE = 1       # TPDO sent on every SYNC; RPDO applied on the next SYNC


def _var(name: str, index: int, subindex: int, data_type: int, access: str = 'rw',
         default: int = 0) -> odlib.ODVariable:
    var = odlib.ODVariable(name, index, subindex)
    var.data_type = data_type
    var.access_type = access
    var.default = default
    return var


def _pdo_comm(name: str, index: int) -> odlib.ODRecord:
    rec = odlib.ODRecord(name, index)
    rec.add_member(_var('Highest sub-index supported', index, 0, UNSIGNED8, 'const', 6))
    rec.add_member(_var('COB-ID', index, 1, UNSIGNED32, 'rw', 0x80000000))
    rec.add_member(_var('Transmission type', index, 2, UNSIGNED8, 'rw', 0xFF))
    rec.add_member(_var('Inhibit time', index, 3, UNSIGNED16))
    rec.add_member(_var('Event timer', index, 5, UNSIGNED16))
    rec.add_member(_var('SYNC start value', index, 6, UNSIGNED8))
    return rec


def _pdo_map(name: str, index: int) -> odlib.ODRecord:
    rec = odlib.ODRecord(name, index)
    rec.add_member(_var('Number of mapped objects', index, 0, UNSIGNED8))
    for sub in range(1, 9):
        rec.add_member(_var(f'Mapped object {sub}', index, sub, UNSIGNED32))
    return rec


def build_object_dictionary() -> odlib.ObjectDictionary:
    """A fresh object dictionary with the CiA 301/402 objects listed in this module."""
    od = odlib.ObjectDictionary()
    for var in (
            _var('Device type', DEVICE_TYPE, 0, UNSIGNED32, 'ro', DEVICE_TYPE_SERVO),
            _var('Error register', ERROR_REGISTER, 0, UNSIGNED8, 'ro'),
            _var('COB-ID SYNC', COB_ID_SYNC, 0, UNSIGNED32, 'rw', 0x80),
            _var('Communication cycle period', COMM_CYCLE_PERIOD, 0, UNSIGNED32),
            _var('Producer heartbeat time', PRODUCER_HEARTBEAT, 0, UNSIGNED16),
            _var('Abort connection option code', ABORT_CONNECTION_OPTION, 0, INTEGER16, 'rw',
                 ABORT_FAULT),
            _var('Error code', ERROR_CODE, 0, UNSIGNED16, 'ro'),
            _var('Controlword', CONTROLWORD, 0, UNSIGNED16),
            _var('Statusword', STATUSWORD, 0, UNSIGNED16, 'ro'),
            _var('Quick stop option code', QUICK_STOP_OPTION, 0, INTEGER16, 'rw', 2),
            _var('Modes of operation', MODES_OF_OPERATION, 0, INTEGER8),
            _var('Modes of operation display', MODES_OF_OPERATION_DISPLAY, 0, INTEGER8, 'ro'),
            _var('Position actual value', POSITION_ACTUAL, 0, INTEGER32, 'ro'),
            _var('Velocity actual value', VELOCITY_ACTUAL, 0, INTEGER32, 'ro'),
            _var('Target torque', TARGET_TORQUE, 0, INTEGER16),
            _var('Max torque', MAX_TORQUE, 0, UNSIGNED16, 'rw', 1000),
            _var('Motor rated torque', MOTOR_RATED_TORQUE, 0, UNSIGNED32),
            _var('Torque actual value', TORQUE_ACTUAL, 0, INTEGER16, 'ro')):
        od.add_object(var)
    ip = odlib.ODRecord('Interpolation time period', INTERPOLATION_TIME_PERIOD)
    ip.add_member(_var('Highest sub-index supported', INTERPOLATION_TIME_PERIOD, 0, UNSIGNED8,
                       'const', 2))
    ip.add_member(_var('Interpolation time period value', INTERPOLATION_TIME_PERIOD, 1,
                       UNSIGNED8, 'rw', 1))
    ip.add_member(_var('Interpolation time index', INTERPOLATION_TIME_PERIOD, 2, INTEGER8,
                       'rw', -3))
    od.add_object(ip)
    hb = odlib.ODRecord('Consumer heartbeat time', CONSUMER_HEARTBEAT)
    hb.add_member(_var('Highest sub-index supported', CONSUMER_HEARTBEAT, 0, UNSIGNED8,
                       'const', 1))
    hb.add_member(_var('Consumer heartbeat time 1', CONSUMER_HEARTBEAT, 1, UNSIGNED32))
    od.add_object(hb)
    for n in range(4):
        od.add_object(_pdo_comm(f'RPDO{n + 1} communication parameter', RPDO_COMM + n))
        od.add_object(_pdo_map(f'RPDO{n + 1} mapping parameter', RPDO_MAP + n))
        od.add_object(_pdo_comm(f'TPDO{n + 1} communication parameter', TPDO_COMM + n))
        od.add_object(_pdo_map(f'TPDO{n + 1} mapping parameter', TPDO_MAP + n))
    return od
