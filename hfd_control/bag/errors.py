"""Exceptions of the bag package: one class per thing that can go wrong.

:class:`BagError` derives from :class:`hfd_control.core.errors.HfdError`, the one error root.
"""
from hfd_control.core.errors import HfdError


class BagError(HfdError):
    """Base class of every bag error."""


class MessageDefinitionError(BagError):
    """A message type's ``.msg`` definition or type hash cannot be found."""


class BagWriteError(BagError):
    """A bag cannot be created or written (existing path, unknown topic, closed writer)."""


class BagReadError(BagError):
    """A bag directory or its ``.mcap`` file is missing, malformed or not a ROS 2 bag."""


class BagCorruptError(BagReadError):
    """A chunk or the data section of an ``.mcap`` file fails its CRC (or does not decode)."""


class RecoveryError(BagError):
    """A truncated ``.mcap`` file holds nothing that can be recovered."""
