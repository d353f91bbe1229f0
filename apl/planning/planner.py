"""The task-planner contract: PDDL in, ranked ground plans out, with a status and metrics.

Shaped after unified-planning's engines: a planner has a name, says whether it can return
more than one plan, and ``solve`` returns a :class:`PlanResult` whose status is an enum and
whose metrics are numbers. Plans are lists of ground actions written as PDDL strings,
``"(pick robot b0)"``, best first. Names may come back lower-cased; callers match them
case-insensitively.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from typing import Protocol, runtime_checkable


class PlanStatus(StrEnum):
    SOLVED = "solved"
    UNSOLVABLE = "unsolvable"
    TIMEOUT = "timeout"
    #: the planner stopped at a bound on its own work (not on time): nothing proven
    BUDGET = "budget"
    ERROR = "error"


@dataclass
class PlanResult:
    """What a planner returns. ``plans`` is empty unless ``status`` is SOLVED."""

    status: PlanStatus
    plans: list[list[str]] = field(default_factory=list)
    metrics: dict[str, float] = field(default_factory=dict)
    message: str = ""


@runtime_checkable
class TaskPlanner(Protocol):
    """A PDDL planner. ``multi_plan`` is true when it can return more than one plan."""

    name: str
    multi_plan: bool

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        """Plan for the PDDL ``domain`` and ``problem`` texts within ``timeout`` seconds."""
        ...
