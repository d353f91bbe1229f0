"""Child processes that do not outlive the process that started them.

A sweep's Dask nanny kills a worker that does not stop within a few seconds of Ctrl-C with
SIGKILL. The worker's forked evaluation child (apl.background) and that child's planner
process would then run on with init as their parent, for minutes, on cores the next run
needs (one Ctrl-C can leave two evaluation children and a SymK search behind).
On Linux the kernel can send a child a signal when its parent dies (``PR_SET_PDEATHSIG``);
elsewhere nothing is set, and such a child still ends when its own work or limits do.

The kernel sends the signal when the *thread* that forked the child ends, not the
process: apl forks from the thread that runs the loop or the planner, which lives as long
as the child's result is wanted.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

#: prctl(2) option: the signal to get when the parent dies
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """In a child just forked from ``parent``: be SIGKILLed when ``parent`` dies, and end
    now if it already has (the child would otherwise have been reparented already)."""
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:
        os._exit(1)
