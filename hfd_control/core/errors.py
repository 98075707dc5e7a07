"""Exceptions of the control core.

Every message says what was wrong and what is allowed, e.g.
``trajectory.stroke_mm must be > 0 mm, got -5``.
"""


class HfdError(Exception):
    """Base class of every error raised by hfd_control (the bag and CiA 402 errors included:
    :class:`hfd_control.bag.errors.BagError`, :class:`hfd_control.cia402.errors.Cia402Error`)."""


class ConfigError(HfdError, ValueError):
    """A configuration value is missing, of the wrong type or out of range."""


class DesignError(HfdError, RuntimeError):
    """A control design step failed (unstable loop, infeasible specification, ...)."""
