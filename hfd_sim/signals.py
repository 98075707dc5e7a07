"""SIGINT/SIGTERM for the runners (``python -m hfd_sim.run``, ``test/bench`` soak): stop cleanly.

Without this, SIGTERM killed the runner at once (the node processes of ``--processes`` were left
running, orphaned, and a ``--record`` bag had no index) and SIGINT printed a traceback.
:func:`stop_on_signals` turns the first SIGINT or SIGTERM into :class:`Interrupted`, raised in the
main thread — at once, or, inside :func:`deferred` (the runner's spin loops, where a node
callback may be running: an exception raised there is logged FATAL by rclpy and loses the message
being written), at the runner's next :func:`check_stop`. The runner's ``finally`` blocks then
stop every child (SIGINT, a bounded wait, then SIGKILL: ``hfd_sim.processes.stop_processes``)
and finish the bag, and the command prints one line. Further signals during that clean-up are
counted and ignored (it is bounded: ``STOP_WAIT_S`` for the children, the recorder's drain), so
a second Ctrl-C cannot leave a half-written bag.

rclpy installs its own signal handlers only for the default context; the runners use their own
``Context``, so nothing here competes with rclpy.
"""
from __future__ import annotations

import contextlib
import signal
from typing import Dict, Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (a ``KeyboardInterrupt``, so ``except Exception`` in the
    code between does not swallow it)."""

    def __init__(self, signum: int) -> None:
        self.signum = signum
        self.name = signal.Signals(signum).name
        super().__init__(f'stopped by {self.name}')

    @property
    def exit_code(self) -> int:
        """Shell convention: 128 + signal number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + int(self.signum)


class _State:
    def __init__(self) -> None:
        self.first = None       # the signal that stops the run
        self.pending = False    # noted inside deferred(), not raised yet
        self.ignored = 0        # signals after the first
        self.defer = 0          # depth of deferred()
        self.wakers: list = []  # called when a signal is noted inside deferred()


_CURRENT: list = []             # the state of the innermost stop_on_signals()


def check_stop() -> None:
    """Raise :class:`Interrupted` if a signal was noted inside :func:`deferred` (call it from
    the runner's own loop, between two spins)."""
    if _CURRENT and _CURRENT[-1].pending:
        _CURRENT[-1].pending = False
        raise Interrupted(_CURRENT[-1].first)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Within the block a stop signal is only noted; :func:`check_stop` raises it (and the end
    of the block, when left normally). No effect outside :func:`stop_on_signals`."""
    if not _CURRENT:
        yield
        return
    state = _CURRENT[-1]
    state.defer += 1
    try:
        yield
    finally:
        state.defer -= 1
    check_stop()


@contextlib.contextmanager
def wake_on_stop(wake) -> Iterator[None]:
    """Call ``wake()`` (no arguments, must not raise) from the signal handler when a stop signal
    is noted inside :func:`deferred` — e.g. complete the future a spin waits on: rclpy 7.1.6's
    EventsExecutor does not return from a timed ``spin_until_future_complete`` while events
    keep coming (a lock-step graph never idles), so a flag alone is not seen."""
    if not _CURRENT:
        yield
        return
    state = _CURRENT[-1]
    state.wakers.append(wake)
    try:
        if state.pending:
            wake()
        yield
    finally:
        state.wakers.remove(wake)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[_State]:
    """Within the block, the first SIGINT/SIGTERM raises :class:`Interrupted` (at once, or at
    the next :func:`check_stop` inside :func:`deferred`); later ones are ignored (counted in
    ``state.ignored``). The previous handlers are restored at the end."""
    state = _State()

    def handler(signum, _frame):
        if state.first is not None:
            state.ignored += 1
            return
        state.first = signum
        if state.defer:
            state.pending = True
            for wake in list(state.wakers):
                wake()
            return
        raise Interrupted(signum)

    previous: Dict[int, object] = {}
    for sig in STOP_SIGNALS:
        previous[sig] = signal.signal(sig, handler)
    _CURRENT.append(state)
    try:
        yield state
    finally:
        _CURRENT.remove(state)
        for sig, old in previous.items():
            signal.signal(sig, old)
