"""``python -m hfd_sim.child MODULE [ARGS...]``: run MODULE as ``__main__``, dying with the runner.

The runner of ``--processes`` starts each node through this wrapper. Before the node's module is
imported (the process is still single-threaded, so this is safe, unlike a ``preexec_fn`` in the
runner, which has DDS threads), it asks Linux for SIGTERM when the parent dies
(``prctl(PR_SET_PDEATHSIG)``): a runner killed with SIGKILL, which can clean up nothing, no
longer leaves orphaned node processes behind. ``HFD_PARENT_PID`` (set by the runner) catches the
race of a parent that died before the ``prctl``. A node's own SIGTERM shutdown took 3.6-5.5 s
here (DDS teardown); a daemon thread bounds it: :data:`KILL_AFTER_S` after the parent is gone the
process ends with SIGKILL. Elsewhere than Linux it just runs the module.
"""
import ctypes
import os
import runpy
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
#: After the parent is gone, SIGKILL this process if its SIGTERM shutdown takes longer [s].
KILL_AFTER_S = 5.0
POLL_S = 0.5


def _reaper(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(POLL_S)
    # The kernel ends the process when the alarm fires (SIGALRM's default action; nothing here
    # handles it), so the bound holds even if this thread never gets the interpreter lock
    # again: under load, one node's DDS teardown kept the process alive > 10 s in a CI run.
    signal.alarm(int(KILL_AFTER_S))
    time.sleep(KILL_AFTER_S)
    os.kill(os.getpid(), signal.SIGKILL)


def die_with_parent() -> None:
    """SIGTERM this process when its parent exits (Linux); exit now if it already did."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        return
    expected = os.environ.get('HFD_PARENT_PID')
    if expected and os.getppid() != int(expected):
        sys.exit(f'{sys.argv[1] if len(sys.argv) > 1 else "hfd_sim.child"}: the runner '
                 f'(pid {expected}) is gone; not starting')
    threading.Thread(target=_reaper, args=(os.getppid(),), name='hfd-reaper',
                     daemon=True).start()


def main() -> None:
    if len(sys.argv) < 2:
        sys.exit('usage: python -m hfd_sim.child MODULE [ARGS...]')
    die_with_parent()
    module = sys.argv[1]
    sys.argv = [module] + sys.argv[2:]
    runpy.run_module(module, run_name='__main__', alter_sys=True)


if __name__ == '__main__':
    main()
