"""SymK's top-k search, run as a command on the planner driver that up-symk installs.

unified-planning's SymK engine first parses the PDDL apl wrote, with pyparsing, and then
writes it out again for SymK's own translator. On learned Blocks domains (210-372 ground
operators) that parse took 1.1-1.3 s of a 3.8-s call, and the engine's result polling
most of the rest, where the driver run on the same files took 1.2-2.0 s for the same 8
plans (docs/notes/2026-12-17-performance-s09-blocks-evaluation-symk.md). So apl runs the
driver itself, as a :class:`~apl.plugins.planners.command.CommandPlanner`: same binary,
same search, same plans, without the round trip.
"""

from __future__ import annotations

import shlex
import sys
from importlib import resources

from apl.planning.planner import PlanResult, PlanStatus
from apl.plugins.planners.command import CommandPlanner

#: the driver's exit codes for a task it found unsolvable (translator, search) or could not
#: solve with a complete search (the top-k search ends so once no further plan exists)
UNSOLVABLE_EXITS = frozenset({10, 11, 12})


def driver() -> str:
    """The path of the SymK driver (Fast Downward's ``fast-downward.py``) in up-symk."""
    return str(resources.files("up_symk").joinpath("symk", "fast-downward.py"))


class SymkPlanner(CommandPlanner):
    """SymK's ``symk_bd`` top-k search: the ``max_plans`` cheapest plans, loop-free unless
    ``loopless`` is false.

    SymK also lists plans that only extend a cheaper plan with steps after the goal already
    holds; those are dropped, so fewer than ``max_plans`` may come back.
    """

    name = "symk"

    def __init__(self, loopless: bool = True) -> None:
        search = (
            f"symk_bd(simple={str(loopless).lower()},"
            "plan_selection=top_k(num_plans={max_plans},dump_plans=false))"
        )
        argv = [sys.executable, driver(), "--plan-file", "{plan}", "--sas-file", "output.sas"]
        super().__init__(
            shlex.join([*argv, "{domain}", "{problem}", "--search", search]), multi_plan=True
        )
        self.loopless = loopless

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        result = super().solve(domain, problem, max_plans=max_plans, timeout=timeout)
        if result.status is PlanStatus.SOLVED:
            plans: list[list[str]] = []
            for plan in result.plans:  # cheapest first
                if not any(plan[: len(p)] == p for p in plans):
                    plans.append(plan)
            return PlanResult(PlanStatus.SOLVED, plans, result.metrics, result.message)
        if result.status is PlanStatus.ERROR and result.metrics.get("exit_code") in (
            UNSOLVABLE_EXITS
        ):
            return PlanResult(PlanStatus.UNSOLVABLE, [], result.metrics, "symk: no plan exists")
        return result
