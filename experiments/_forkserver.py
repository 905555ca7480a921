"""Dying with the parent process, for the local executor's workers and fork server.

The fork server is a child of the runner and the parent of every worker.  Workers
ask to die with their parent (:func:`die_with_parent` in the pool initializer);
importing this module in the fork server (it is first in the fork server's preload
list) makes the fork server die with the runner in the same way, so a SIGKILLed
runner leaves no worker computing runs that nobody will write.  The import acts
only in the fork server (a process started by ``multiprocessing.forkserver``),
never in a process that merely imports the module.
"""

import signal
import sys


def die_with_parent() -> None:
    """Ask the kernel for SIGKILL when the parent process dies (Linux ``PR_SET_PDEATHSIG``)."""
    if sys.platform != "linux":
        return
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - no prctl in this libc
        pass


def _in_fork_server() -> bool:
    return sys.argv[:1] == ["-c"] and "multiprocessing.forkserver" in sys.modules


if _in_fork_server():
    die_with_parent()
