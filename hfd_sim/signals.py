"""SIGINT/SIGTERM for the runners (``python -m hfd_sim.run``, ``test/bench`` soak): stop cleanly.

Without this, SIGTERM killed the runner at once (the node processes of ``--processes`` were left
running, orphaned, and a ``--record`` bag had no index) and SIGINT printed a traceback.
:func:`stop_on_signals` turns the first SIGINT or SIGTERM into :class:`Interrupted`, raised in the
main thread; the runner's ``finally`` blocks then stop every child (SIGINT, a bounded wait, then
SIGKILL: ``hfd_sim.graph._stop``) and finish the bag, and the command prints one line. Further
signals during that clean-up are counted and ignored (it is bounded: 5 s for the children, the
recorder's drain), so a second Ctrl-C cannot leave a half-written bag.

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
        self.first = None
        self.ignored = 0


@contextlib.contextmanager
def stop_on_signals() -> Iterator[_State]:
    """Within the block, the first SIGINT/SIGTERM raises :class:`Interrupted`; later ones are
    ignored (counted in ``state.ignored``). The previous handlers are restored at the end."""
    state = _State()

    def handler(signum, _frame):
        if state.first is None:
            state.first = signum
            raise Interrupted(signum)
        state.ignored += 1

    previous: Dict[int, object] = {}
    for sig in STOP_SIGNALS:
        previous[sig] = signal.signal(sig, handler)
    try:
        yield state
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
