"""Imported by the local executor's fork server before it forks any worker.

The fork server is a child of the runner and the parent of every worker.  Workers
ask to die with their parent (``PR_SET_PDEATHSIG`` in the pool initializer); this
module makes the fork server die with the runner in the same way, so a SIGKILLed
runner leaves no worker computing runs that nobody will write.  It acts only in
the fork server (a process started by ``multiprocessing.forkserver``), never in a
process that merely imports it.
"""

import signal
import sys


def _in_fork_server() -> bool:
    return sys.argv[:1] == ["-c"] and "multiprocessing.forkserver" in sys.modules


if sys.platform == "linux" and _in_fork_server():
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # pragma: no cover - no prctl in this libc
        pass
