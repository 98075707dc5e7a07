""""All inputs of sample k are here": the join of a node's sampled inputs by stamp.

A node whose block needs several inputs of one sample (controller: ``z[k]`` and the reference;
saturation: ``u0[k]`` and ``v[k]``; allocator: ``u0[k]``, ``u[k]``, ``v_applied[k]``) puts each
accepted message into one :class:`SampleInputs` and steps once :meth:`SampleInputs.put` says
that the sample is complete. The messages come from different writers on different paths, so
any of them may arrive first; their stamps have passed the node's :class:`StampGate` already.
"""
from collections import deque
from typing import Any, Deque, Dict, Optional, Sequence, Tuple


class SampleInputs:
    """The inputs one node joins per sample, by name.

    * a *latest* input (``latest``: name -> value before the first message) holds its newest
      sample: ``stamp[name]`` [ns] (None: none yet, or consumed) and ``value[name]``;
    * a *queued* input (``queued``: names) can run samples ahead of the others (the nominal
      force of k+1 before the applied force of k): up to ``depth`` samples in stamp order.

    Sample ``t`` is complete when every latest input holds ``t`` and every queued one has it;
    queued samples older than ``t`` can no longer complete and are dropped by the check.
    """

    __slots__ = ('stamp', 'value', '_queues')

    def __init__(self, latest: Optional[Dict[str, Any]] = None, queued: Sequence[str] = (),
                 depth: int = 64) -> None:
        latest = latest or {}
        self.stamp: Dict[str, Optional[int]] = dict.fromkeys(latest)
        self.value: Dict[str, Any] = dict(latest)
        self._queues: Dict[str, Deque[Tuple[int, Any]]] = {
            name: deque(maxlen=depth) for name in queued}

    def put(self, name: str, t_ns: int, value: Any) -> bool:
        """Store the sample ``t_ns`` of input ``name``; True when that sample is complete."""
        queue = self._queues.get(name)
        if queue is None:
            self.stamp[name] = t_ns
            self.value[name] = value
        else:
            queue.append((t_ns, value))
        return self.complete(t_ns)

    def complete(self, t_ns: Optional[int]) -> bool:
        """Every input holds (latest) or has (queued) the sample stamped ``t_ns``."""
        if t_ns is None:
            return False
        for stamp in self.stamp.values():
            if stamp != t_ns:
                return False
        for queue in self._queues.values():
            while queue and queue[0][0] < t_ns:
                queue.popleft()
            if not queue or queue[0][0] != t_ns:
                return False
        return True

    def has(self, name: str) -> bool:
        """A latest input holds a sample (not consumed)."""
        return self.stamp[name] is not None

    def consume(self, name: str) -> None:
        """Mark the latest input's sample as used: the next complete sample needs a new one."""
        self.stamp[name] = None

    def pop(self, name: str) -> Any:
        """The oldest queued value of ``name`` (the complete sample's), removed."""
        return self._queues[name].popleft()[1]
