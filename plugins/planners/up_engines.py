"""Planners from unified-planning: Fast Downward, and any installed engine by name.

Each call parses the PDDL strings with unified-planning's ``PDDLReader`` and hands the
problem to the engine, which writes its own files and runs its own subprocess. Timeouts are
unified-planning's: on expiry it sends SIGTERM to the engine's whole process group, so the
driver and the search binary it started both stop. The engine object is made per call, so a
planner here holds only names and options and pickles cleanly (for dask workers).
"""

from __future__ import annotations

import os
import time
from typing import Any

from unified_planning.engines import LogLevel
from unified_planning.engines import PlanGenerationResultStatus as UPStatus
from unified_planning.environment import Environment, get_environment
from unified_planning.io import PDDLReader
from unified_planning.model import Problem
from unified_planning.plans import SequentialPlan
from unified_planning.shortcuts import OneshotPlanner

from apl.planning.planner import PlanResult, PlanStatus
from apl.registry import PluginError

_STATUS = {
    UPStatus.SOLVED_SATISFICING: PlanStatus.SOLVED,
    UPStatus.SOLVED_OPTIMALLY: PlanStatus.SOLVED,
    UPStatus.UNSOLVABLE_PROVEN: PlanStatus.UNSOLVABLE,
    UPStatus.UNSOLVABLE_INCOMPLETELY: PlanStatus.UNSOLVABLE,
    UPStatus.TIMEOUT: PlanStatus.TIMEOUT,
}


def _environment() -> Environment:
    """unified-planning's global environment, set up for PDDL that apl or a user writes.

    The credits banner goes off (it prints on stdout), and an object may share its name
    with a type (``robot - robot``), which PDDL allows and unified-planning refuses by default.
    """
    env = get_environment()
    env.credits_stream = None
    env.error_used_name = False
    return env


def _parse(domain: str, problem: str) -> Problem:
    return PDDLReader(_environment()).parse_problem_string(domain, problem)


def _plan_strings(plan: Any) -> list[str]:
    """A unified-planning SequentialPlan as ``"(name arg ...)"`` strings."""
    if not isinstance(plan, SequentialPlan):
        raise TypeError(f"expected a sequential plan, got {type(plan).__name__}")
    steps = []
    for ai in plan.actions:
        args = [p.object().name if p.is_object_exp() else str(p) for p in ai.actual_parameters]
        steps.append("(" + " ".join([ai.action.name, *args]) + ")")
    return steps


def _own_sas_file(engine: Any) -> Any:
    """Send a Fast Downward-family driver's translator output into the engine's temp folder.

    Without ``--sas-file`` the driver (Fast Downward's and SymK's) writes ``output.sas`` in
    the current folder: two runs at once (dask workers, parallel tests) overwrite each other's
    task, and a run killed at its timeout leaves the file behind. The engine's command builders
    are wrapped on this instance only; engines with other drivers are left as they are.
    """
    for attr in ("_get_cmd", "_get_anytime_cmd"):
        build = getattr(engine, attr, None)
        if build is None:
            continue

        def with_sas_file(domain: str, problem: str, plan: str, build: Any = build) -> list[Any]:
            cmd = list(build(domain, problem, plan))
            if len(cmd) > 1 and str(cmd[1]).endswith("fast-downward.py"):
                cmd[2:2] = ["--sas-file", os.path.join(os.path.dirname(plan), "output.sas")]
            return cmd

        setattr(engine, attr, with_sas_file)
    return engine


def _failure(err: Exception, start: float) -> PlanResult:
    return PlanResult(
        PlanStatus.ERROR,
        message=f"{type(err).__name__}: {err}".splitlines()[0],
        metrics={"plan_time_s": time.perf_counter() - start},
    )


def _check_max_plans(max_plans: int) -> None:
    if max_plans < 1:
        raise ValueError(f"max_plans must be at least 1, got {max_plans}")


class OneshotEngine:
    """One plan from the unified-planning oneshot engine ``engine`` (with its ``params``)."""

    multi_plan = False

    def __init__(self, engine: str, params: dict[str, Any] | None = None, name: str = "") -> None:
        factory = _environment().factory
        oneshot = [n for n in factory.engines if factory.engine(n).is_oneshot_planner()]
        if engine not in oneshot:
            choices = ", ".join(oneshot)
            raise PluginError(
                f"unified-planning has no oneshot planner {engine!r}; installed: {choices}"
            )
        self.engine = engine
        self.params = dict(params or {})
        self.name = name or f"up:{engine}"

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        """Parse, run the engine once under ``timeout`` and map its status onto PlanStatus."""
        _check_max_plans(max_plans)
        start = time.perf_counter()
        try:
            up_problem = _parse(domain, problem)
            with OneshotPlanner(name=self.engine, params=self.params or None) as planner:
                _own_sas_file(planner)
                result = planner.solve(up_problem, timeout=timeout)
            plans = [_plan_strings(result.plan)] if result.plan is not None else []
        except Exception as err:  # bad PDDL, unsupported problem kind, engine crash
            return _failure(err, start)
        metrics = {"plan_time_s": time.perf_counter() - start}
        status = _STATUS.get(result.status, PlanStatus.ERROR)
        if status is PlanStatus.SOLVED and plans:
            return PlanResult(status, plans=plans, metrics=metrics)
        if status is PlanStatus.SOLVED:  # "solved" without a plan is the engine's bug
            status = PlanStatus.ERROR
        return PlanResult(status, metrics=metrics, message=_describe(result))


def _describe(result: Any) -> str:
    """The engine's status name and the last line it logged (stderr first), for a failure."""
    head = f"{result.engine_name} returned {result.status.name}"
    logs = result.log_messages or []
    for errors in (True, False):
        text = "\n".join(log.message for log in logs if (log.level == LogLevel.ERROR) == errors)
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        if lines:
            return f"{head}: {lines[-1]}"
    return head


class FastDownwardPlanner(OneshotEngine):
    """Fast Downward's A* with LM-cut (the paper's search) through up-fast-downward; one plan.

    Optimal search matters here: the bilevel planner gets its further sketches by asking
    again with the failed ones forbidden, and an optimal planner then returns the next
    cheapest distinct plan, where a satisficing one (lama, ``up:fast-downward``) tends to
    keep the failed plan's first steps.
    """

    def __init__(self, **params: Any) -> None:
        super().__init__("fast-downward-opt", params, name="fast-downward")


def engine_planner(name: str, **params: Any) -> OneshotEngine:
    """``up:NAME``: any installed unified-planning oneshot engine, with ``params`` as options."""
    return OneshotEngine(name, params)
