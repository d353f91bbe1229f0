"""A planning time limit counted in CPU seconds, with the wall clock as a safety net.

The paper gives each task 10 s. Counted on the wall clock, those seconds depend on what
else the machine runs: at load 6-8 on this project's 2-core machine a process gets a
quarter of a core, and a Blocks evaluation that solved 50 of 50 tasks before and after
solved 19 with 31 tasks stopped by the clock (Blocks seed 1 at 640 transitions:
docs/notes/2026-12-17-results-s10-blocks-main-seed1.md). CPU seconds of the planning
itself do not grow with the load, so apl counts a task's limit in them: those of the
thread that plans (:func:`time.thread_time`, so neither another thread of a Dask worker
nor a forked evaluation beside it is counted) plus those of the planner processes it ran
and waited for, which the caller adds as :attr:`Clock.children_s`. On an idle machine a
CPU second is a wall second, so the paper's behaviour is kept there.

A limit in CPU seconds alone would let a planner that blocks without computing (a hung
binary, a sleeping plugin) hold a task forever, so the wall clock still stops a task
after :data:`WALL_FACTOR` times its limit. That fires only on a machine loaded past that
factor, or on a planner that hangs; :attr:`Clock.wall_fired` says which limit ended it.
"""

from __future__ import annotations

import time

#: how many times its CPU limit a task may take on the wall clock before it is stopped
#: anyway: past load 8 on 2 cores (a quarter of a core each) there is still room
WALL_FACTOR = 5.0


class Clock:
    """``limit_s`` CPU seconds from now, on this thread and the planner processes charged."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = limit_s
        #: CPU seconds of planner processes that ran for this clock's work and were waited for
        self.children_s = 0.0
        #: whether the wall-clock safety net, not the CPU limit, ended the work
        self.wall_fired = False
        self._cpu0 = time.thread_time()
        self._wall0 = time.perf_counter()

    def cpu_s(self) -> float:
        """CPU seconds used so far: this thread's and the charged planner processes'."""
        return time.thread_time() - self._cpu0 + self.children_s

    def wall_s(self) -> float:
        return time.perf_counter() - self._wall0

    def left(self) -> float:
        """CPU seconds left (negative once past the limit)."""
        return self.limit_s - self.cpu_s()

    def wall_left(self) -> float:
        """Wall seconds left before the safety net fires."""
        return self.limit_s * WALL_FACTOR - self.wall_s()

    def expired(self) -> bool:
        """Whether the CPU limit or the wall-clock safety net has run out.

        At the limit itself the clock has run out, so that :meth:`left`, read before this
        returned False, is positive: a caller can pass it on as a planner's timeout.
        """
        if self.cpu_s() >= self.limit_s:
            return True
        if self.wall_left() < 0:
            self.wall_fired = True
            return True
        return False

    def spent(self) -> str:
        """Which limit ran out, for a failure's reason: ``"10 CPU s"``."""
        if self.wall_fired:
            return f"{self.wall_s():.3g} s of wall clock (the safety net)"
        return f"{self.limit_s:g} CPU s"
