"""Exceptions of the CANopen CiA 402 subpackage (one module, specific messages).

:class:`Cia402Error` derives from :class:`hfd_control.core.errors.HfdError`, the one error root.
"""
from __future__ import annotations

from hfd_control.core.errors import HfdError


class Cia402Error(HfdError):
    """Base class of every error raised by :mod:`hfd_control.cia402`."""


class UnitsConfigError(Cia402Error):
    """The drive-units file (``config/cia402.yaml``) is missing a field or holds a bad value."""


class BusError(Cia402Error):
    """A CAN/CANopen transfer failed: no SDO answer, no TPDO within the cycle timeout."""


class StateMachineError(Cia402Error):
    """A drive did not reach the requested CiA 402 state within the allowed number of cycles."""
