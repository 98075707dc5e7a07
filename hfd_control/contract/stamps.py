"""Sample-stamp rules of the contract: the period in whole nanoseconds and the stamp checks.

Every sampled topic is stamped with the sample time ``k * dt`` [s], as integer nanoseconds
(:func:`dt_to_ns`, :data:`NS_PER_S`). A node takes a stamp only if it is later than the last one
on that topic, neither stale nor in the future of the node's time (:class:`StampGate`,
:class:`NodeTime`) and, in lock-step, on the sample grid. :data:`REASONS` lists every reason a
message is dropped (the codec's and the stamp checks'); each is a counter on ``/hfd/diagnostics``.

Import rule: the standard library only (``typing``), and no other module of
:mod:`hfd_control.contract`: the codec builds on this one. Never rclpy, a message package, numpy
or the rest of ``hfd_control``; the core reads no clock, and neither does this module.
"""
from typing import Optional


#: Reasons a message is dropped; each is a counter on /hfd/diagnostics.
REASONS = ('malformed', 'wrong_names', 'wrong_length', 'non_finite', 'out_of_order', 'stale',
           'future', 'off_grid')

NS_PER_S = 1_000_000_000


def dt_to_ns(dt: float) -> int:
    """Sample period [s] -> integer nanoseconds; raises if ``dt`` is not a whole number of ns."""
    dt_ns = round(dt * NS_PER_S)
    if dt_ns <= 0 or abs(dt_ns - dt * NS_PER_S) > 1e-3:
        raise ValueError(f'sample period must be a positive whole number of ns, got {dt!r} s')
    return dt_ns


class StampGate:
    """Stamp checks of one subscription against its own history and the node's time.

    A stamp ``t`` [ns] is dropped as

    * ``out_of_order`` if ``t`` is not later than the last accepted stamp on this topic,
    * ``stale`` if ``t < now - max_age``, ``future`` if ``t > now + max_lead``, where ``now`` is
      the newest stamp the node accepted on any input (:class:`NodeTime`),
    * ``off_grid`` (lock-step only) if ``t`` is not a whole number of sample periods.
    """

    __slots__ = ('clock', 'last_ns', 'grid_ns')

    def __init__(self, clock: 'NodeTime', grid_ns: int = 0) -> None:
        self.clock = clock
        self.last_ns: Optional[int] = None
        self.grid_ns = grid_ns

    def check(self, t_ns: int) -> Optional[str]:
        """Reason to drop a message stamped ``t_ns``, or ``None`` (then the stamp is taken)."""
        last = self.last_ns
        if last is not None and t_ns <= last:
            return 'out_of_order'
        clock = self.clock
        now = clock.now_ns
        if now is not None:
            if t_ns < now - clock.max_age_ns:
                return 'stale'
            if t_ns > now + clock.max_lead_ns:
                return 'future'
        if self.grid_ns and t_ns % self.grid_ns:
            return 'off_grid'
        self.last_ns = t_ns
        if now is None or t_ns > now:
            clock.now_ns = t_ns
        return None


class NodeTime:
    """The node's notion of time: the newest accepted input stamp [ns], with age/lead limits."""

    __slots__ = ('now_ns', 'max_age_ns', 'max_lead_ns')

    def __init__(self, max_age_s: float, max_lead_s: float) -> None:
        self.now_ns: Optional[int] = None
        self.set_limits(max_age_s, max_lead_s)

    def set_limits(self, max_age_s: float, max_lead_s: float) -> None:
        """Set the stale [s] and future [s] limits."""
        self.max_age_ns = round(max_age_s * NS_PER_S)
        self.max_lead_ns = round(max_lead_s * NS_PER_S)
