"""The signals of a graph run, recorded without extra topics: one wrapper for every block.

The in-process runner (:mod:`hfd_sim.inprocess`) hands each node its block of one core ``Loop``;
:func:`record_loop` first wraps the five blocks in :class:`Recorded`, which forwards every
attribute to the block and, after each call of a method named in :data:`TAPS`, writes what the
call took or returned into row ``k`` of one :class:`~hfd_control.core.simulation.SampleLog`
(``k`` = the block's samples so far). The log then holds what the offline loop logs, and the
run's JSON comes from it as offline (``core.simulation.loop_metrics``). The process runner's
probe (:mod:`hfd_sim.probe`) fills the same log from the topics.
"""
from __future__ import annotations

import inspect
from typing import Any, Callable, Dict, NamedTuple, Tuple

import numpy as np

from hfd_control.core.simulation import SampleLog


def blank_log(sc, disturbance) -> SampleLog:
    """A zero :class:`SampleLog` of ``sc``'s samples with the run's ``disturbance`` [N]."""
    n = sc.n_steps
    return SampleLog(t=np.arange(n) * sc.dt, y_d=np.zeros(n), z=np.zeros((n, 4)),
                     u0=np.zeros((n, 2)), u=np.zeros((n, 2)), v=np.zeros((n, 2)),
                     proxy=np.zeros((n, 2)), d=np.asarray(disturbance[:n], dtype=float))


class Tap(NamedTuple):
    """After ``block.<method>(*args)`` returned ``out``: ``log.<array>[k] = value(block, args,
    out)``; ``ends_sample``: the call is the block's last of sample k (then ``k += 1``)."""

    method: str
    array: str
    value: Callable[[Any, Tuple[Any, ...], Any], Any]
    ends_sample: bool = True


def _returned(_block, _args, out):
    return out


#: Loop attribute -> what its block's calls record (the SampleLog of ``core.simulation.run_loop``)
TAPS: Dict[str, Tuple[Tap, ...]] = {
    'trajectory': (Tap('sample', 'y_d', lambda _b, _a, out: out[0]),),
    'controller': (Tap('step', 'u0', _returned), Tap('step_z', 'u0', _returned)),
    'saturation': (Tap('step', 'v', lambda _b, args, out: (args[2], out[2])),),   # v, v̂
    'allocator': (Tap('update', 'proxy', lambda block, _a, _o: block.proxy),),
    'plant': (Tap('output', 'z', _returned, ends_sample=False),
              Tap('update', 'u', lambda _b, args, _o: args[:2])),
}


class Recorded:
    """``block`` with its calls of ``taps`` recorded into ``log``; every other attribute is the
    block's. ``_k``: samples recorded so far (a call past the log's end records nothing)."""

    def __init__(self, block: Any, log: SampleLog, taps: Tuple[Tap, ...]) -> None:
        self._block = block
        self._k = 0
        for tap in taps:
            if hasattr(block, tap.method):      # e.g. step_z: Ch. 2 state feedback only
                setattr(self, tap.method, self._tapped(getattr(block, tap.method),
                                                       getattr(log, tap.array), tap))

    def _tapped(self, method, target: np.ndarray, tap: Tap):
        n, value, ends = len(target), tap.value, tap.ends_sample
        block = self._block

        def call(*args):
            out = method(*args)
            k = self._k
            if k < n:
                target[k] = value(block, args, out)
            if ends:
                self._k = k + 1
            return out
        return call

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._block, name)
        if inspect.ismethod(value):
            setattr(self, name, value)      # a bound method of the block: found directly next
        return value


class LoopRecording:
    """The blocks of ``loop`` wrapped in place (:func:`record_loop`) and the log they fill."""

    def __init__(self, loop, log: SampleLog) -> None:
        self.loop, self.log = loop, log
        self.blocks: Dict[str, Recorded] = {}
        for name, taps in TAPS.items():
            self.blocks[name] = Recorded(getattr(loop, name), log, taps)
            setattr(loop, name, self.blocks[name])

    def samples(self, name: str) -> int:
        """Samples block ``name`` (a key of :data:`TAPS`) has completed."""
        return self.blocks[name]._k

    def unwrap(self) -> None:
        """Put the blocks themselves back into the loop."""
        for name, rec in self.blocks.items():
            setattr(self.loop, name, rec._block)


def record_loop(loop) -> LoopRecording:
    """Wrap every block of ``loop`` so that its calls fill a :func:`blank_log` (the lazy
    blocks, each built on first use, are built here)."""
    return LoopRecording(loop, blank_log(loop.scenario, loop.disturbance))
