"""The default planner: pyperplan in-process while a task is small, SymK when it is not.

Most abstract tasks apl meets are small (PickPlace1D's: a millisecond of in-process A*
with LM-cut, no subprocess and no files), and a subprocess planner would cost more than
the search: SymK's translator alone takes about a second. But pyperplan's LM-cut is pure
Python, 5-19 µs per ground operator per state, and early in a Blocks run, with learned
operators of three parameters over six blocks (320-870 ground operators), A* hit the 10-s
timeout on tasks for which SymK's C++ top-k search returned 8 plans in 2.4-5.5 s
(docs/planners.md). So each task is first given
to pyperplan with a work budget (``max_work``: LM-cut evaluations times ground
operators), and only a task that exhausts it goes to SymK, with the time left. Both
return the cheapest loop-free plans first, so the bilevel planner sees the same kind of
sketches either way, and a task's outcome depends on the budget, not on the machine's
load, unless the timeout fires. SymK's own search is bounded only by time; it is given the
CPU seconds left (:mod:`apl.planning.clock`), which do not shrink with the load.
"""

from __future__ import annotations

import time

from apl.planning.clock import Clock
from apl.planning.planner import PlanResult, PlanStatus, PlanStream, solve_by_streaming
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.plugins.planners.symk import SymkPlanner

#: LM-cut evaluations x ground operators before a task goes to SymK (pyperplan spends
#: 5-19 µs per operator per evaluation on learned Blocks domains, 20-35 on a busy
#: machine). With the planner told that parameters bind distinct objects
#: (apl.planning.distinct), Blocks seed 0's tasks needed at most 53,000 at the first
#: retraining and 25,000 at 200 transitions, while every task of its 60-transition
#: checkpoint ran past 200,000 (7-10 s on a busy machine) and left SymK too little time
#: (docs/notes/2026-12-17-performance-s06-distinct-objects.md); without distinct objects
#: the first retraining's tasks needed up to 149,000
MAX_WORK = 60_000


class PortfolioPlanner:
    """pyperplan within ``max_work``, then SymK on what is left of the timeout."""

    name = "portfolio"
    multi_plan = True

    def __init__(self, max_work: int = MAX_WORK) -> None:
        self.first = PyperplanPlanner(max_work=max_work)
        self.then = SymkPlanner()

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        return solve_by_streaming(
            self.stream(domain, problem, max_plans=max_plans, timeout=timeout)
        )

    def stream(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanStream:
        """pyperplan's plans as it finds them; SymK's, all at once, if pyperplan ran out
        of work before its first."""
        start = time.perf_counter()
        clock = Clock(timeout)
        result = yield from self.first.stream(domain, problem, max_plans=max_plans, timeout=timeout)
        if result.status is not PlanStatus.BUDGET:
            return result
        left = clock.left()
        if clock.expired():
            return PlanResult(PlanStatus.TIMEOUT, metrics=result.metrics, message=result.message)
        second = self.then.solve(domain, problem, max_plans=max_plans, timeout=left)
        metrics = {f"pyperplan_{k}": v for k, v in result.metrics.items()} | second.metrics
        metrics["plan_time_s"] = time.perf_counter() - start
        metrics["fallbacks"] = 1.0
        for plan in second.plans:
            yield plan, metrics
        return PlanResult(second.status, second.plans, metrics, second.message)
