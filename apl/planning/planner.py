"""The task-planner contract: PDDL in, ranked ground plans out, with a status and metrics.

Shaped after unified-planning's engines: a planner has a name, says whether it can return
more than one plan, and ``solve`` returns a :class:`PlanResult` whose status is an enum and
whose metrics are numbers. Plans are lists of ground actions written as PDDL strings,
``"(pick robot b0)"``, best first. Names may come back lower-cased; callers match them
case-insensitively.
"""

from __future__ import annotations

from collections.abc import Generator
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


#: what a streaming planner's ``stream`` returns: a generator that yields each plan as the
#: search finds it, with the search's metrics so far, and returns the :class:`PlanResult`
#: of the whole search (the plans it yielded, its status and metrics) when it stops
PlanStream = Generator[tuple[list[str], dict[str, float]], None, PlanResult]


@runtime_checkable
class StreamingPlanner(TaskPlanner, Protocol):
    """A planner that can also hand over its plans one at a time, as it finds them.

    The bilevel planner then refines each sketch before the next is searched for, and
    stops the search once one refines: with 8 sketches asked for and the first refining,
    the search for the other 7 (over half of pyperplan's time on a learned Blocks domain,
    docs/performance.md) is not spent. Exhausting the stream must give what ``solve``
    gives (:func:`solve_by_streaming`), so the sketches tried are the same either way.
    """

    def stream(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanStream:
        """Plan as ``solve`` does, yielding each plan as soon as it is found."""
        ...


def solve_by_streaming(stream: PlanStream) -> PlanResult:
    """The :class:`PlanResult` of a whole stream: what ``solve`` returns."""
    while True:
        try:
            next(stream)
        except StopIteration as done:
            result: PlanResult = done.value
            return result
