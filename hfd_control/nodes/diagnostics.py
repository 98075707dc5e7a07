"""Counters of accepted and rejected messages, and their ``diagnostic_msgs`` form."""
from typing import Any, Dict, Iterable, List, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from hfd_control.contract import parse_status, status_name  # noqa: F401 - re-exported


class Counters:
    """Accepted messages per topic and rejected messages per (topic, reason)."""

    __slots__ = ('accepted', 'rejected', 'state')

    def __init__(self) -> None:
        self.accepted: Dict[str, int] = {}
        self.rejected: Dict[Tuple[str, str], int] = {}
        self.state = 'starting'

    def reject(self, topic: str, reason: str) -> int:
        """Count one rejected message; returns the new count of ``(topic, reason)``."""
        key = (topic, reason)
        n = self.rejected.get(key, 0) + 1
        self.rejected[key] = n
        return n

    def rejected_total(self) -> int:
        """All rejected messages."""
        return sum(self.rejected.values())

    def status(self, node_name: str, hardware_id: str = 'hfd') -> DiagnosticStatus:
        """One ``DiagnosticStatus``: WARN when anything was rejected, keys ``rejected/<topic>/
        <reason>``, ``accepted/<topic>`` and ``state``."""
        total = self.rejected_total()
        st = DiagnosticStatus()
        st.name = status_name(node_name)
        st.hardware_id = hardware_id
        st.level = DiagnosticStatus.WARN if total else DiagnosticStatus.OK
        st.message = f'{self.state}; rejected {total} message(s)'
        values = [KeyValue(key='state', value=self.state)]
        values += [KeyValue(key=f'accepted/{t}', value=str(n))
                   for t, n in sorted(self.accepted.items())]
        values += [KeyValue(key=f'rejected/{t}/{r}', value=str(n))
                   for (t, r), n in sorted(self.rejected.items())]
        st.values = values
        return st


def key_values(pairs: Iterable[Tuple[str, Any]]) -> List[KeyValue]:
    """``KeyValue`` of each ``(key, value)`` (the value as ``str``)."""
    return [KeyValue(key=k, value=str(v)) for k, v in pairs]


def status_of(name: str, level: int, message: str, values: Iterable[Tuple[str, Any]],
              hardware_id: str = 'hfd') -> DiagnosticStatus:
    """One ``DiagnosticStatus`` (``level`` 0..3: OK, WARN, ERROR, STALE) with ``values``."""
    return DiagnosticStatus(level=bytes([int(level)]), name=name, hardware_id=hardware_id,
                            message=message, values=key_values(values))


def diagnostic_array(statuses, stamp) -> DiagnosticArray:
    """``DiagnosticArray`` of ``statuses`` stamped ``stamp``."""
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    arr.status = list(statuses)
    return arr


#: Keys of other nodes' statuses that are read as counts (>= 0 integers).
COUNT_PREFIXES = ('matched/', 'accepted/', 'rejected/')
COUNT_KEYS = ('infeasible_samples', 'sample', 'raw_governed_samples', 'raw_infeasible_samples',
              'raw_clamped_samples', 'u0_model_mismatches', 'controller_switches',
              'late_fits', 'late_identifications', 'bound_qp_solves', 'bound_qp_failures',
              'bound_infeasible_samples', 'bound_raw_infeasible_samples')


def parse_counts(status: DiagnosticStatus) -> Tuple[Dict[str, int], int]:
    """The counts of another node's status as integers, and how many values were malformed.

    ``/hfd/diagnostics`` is open to any node on the domain; a value such as ``lots`` where a
    count belongs (``matched/<topic>``, ``infeasible_samples``, ...) used to raise in the
    subscriber's callback and kill plant_sim. Here it is left out and counted, never raised.
    """
    out: Dict[str, int] = {}
    bad = 0
    for kv in status.values:
        key = kv.key
        if not (key.startswith(COUNT_PREFIXES) or key in COUNT_KEYS):
            continue
        try:
            n = int(kv.value)
        except (TypeError, ValueError):
            bad += 1
            continue
        if n < 0:
            bad += 1
            continue
        out[key] = n
    return out, bad
