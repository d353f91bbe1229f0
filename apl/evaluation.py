"""Evaluation on held-out tasks: plan, execute in the environment, let the expert judge.

A task is solved when the bilevel planner finds a refined plan within its timeout and the
plan, executed for at most ``max_steps`` steps, ends where the expert says the goal holds.
Failures come in the paper's two kinds: *planning* (no refinable plan in time) and
*execution* (a plan ran but the expert disagrees that the goal holds, which with a perfect
simulator means a goal predicate was misinterpreted).
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from apl.abstraction import Interpretation, goal_holds
from apl.operators import GroundOperator
from apl.pddl.writer import pddl_name
from apl.planning.bilevel import BilevelPlanner, BilevelResult, Simulator
from apl.planning.clock import WALL_FACTOR
from apl.structs import Action, Task


@dataclass
class TaskOutcome:
    index: int
    solved: bool
    failure: str  # "", "planning" or "execution"
    reason: str
    seconds: float
    n_actions: int
    #: whether a time limit (CPU seconds, or the wall clock's safety net), not the work
    #: budget, ended the task's planning (apl.planning.clock)
    timed_out: bool = False
    #: the abstract plan refined, one ``(action arg ...)`` PDDL step each (see plan_steps)
    plan: list[str] = field(default_factory=list)
    #: its continuous actions (see action_json); empty when planning failed
    actions: list[dict[str, Any]] = field(default_factory=list)

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> TaskOutcome:
        """The outcome that :func:`dataclasses.asdict` made ``data`` of."""
        return cls(**data)


@dataclass
class EvaluationSummary:
    tasks: int
    solved: int
    planning_failures: int
    execution_failures: int
    median_task_s: float
    outcomes: list[TaskOutcome] = field(default_factory=list)
    #: tasks whose outcome a time limit decided (it may then differ between machines)
    timeouts: int = 0

    def to_json(self, with_outcomes: bool = False) -> dict[str, Any]:
        data = asdict(self)
        if not with_outcomes:
            data.pop("outcomes")
        return data


def plan_steps(sketch: Sequence[GroundOperator]) -> list[str]:
    """An abstract plan as PDDL steps, ``(pick robot b0)``, spelled as the domain file is."""
    return [
        "(" + " ".join([pddl_name(op.name), *(pddl_name(o.name) for o in op.objects)]) + ")"
        for op in sketch
    ]


def action_json(action: Action) -> dict[str, Any]:
    """A continuous action as JSON: its controller's name, object names and parameters."""
    return {
        "controller": action.controller.name,
        "objects": [o.name for o in action.objects],
        "params": [float(x) for x in action.params],
    }


def plan_task(planner: BilevelPlanner, task: Task, index: int, seed: int) -> BilevelResult:
    """Plan for the evaluation task ``index`` exactly as :func:`evaluate` does."""
    return planner.plan(task, np.random.default_rng([seed, index]), name=f"task{index:03d}")


def judge_limit_s(timeout: float) -> float:
    """Wall seconds past which judging one task means the process doing it is stuck.

    Planning a task stops at ``timeout`` CPU seconds, or at :data:`WALL_FACTOR` times that
    on the wall clock (:mod:`apl.planning.clock`); executing its plan is a few simulator
    steps. Twice the wall bound, plus a minute, leaves room for a machine busier than
    that factor; a forked child past it (a lock or thread pool that did not survive the
    fork) is stopped rather than waited for.
    """
    return 2 * WALL_FACTOR * timeout + 60.0


def judge(
    planner: BilevelPlanner,
    task: Task,
    index: int,
    *,
    simulate: Simulator,
    expert: Interpretation,
    seed: int,
    max_steps: int,
) -> TaskOutcome:
    """Plan for the test task ``index``, execute the plan and let the expert judge it.

    The outcome depends on the task, its index and the seed only (and, where a time limit
    decides it, on the machine), not on the tasks judged before it, so an evaluation's
    tasks may be judged in any order, in any process.
    """
    result = plan_task(planner, task, index, seed)
    seconds = result.metrics.get("total_s", 0.0)
    timed_out = bool(result.metrics.get("timed_out", 0.0))
    if not result.solved:
        return TaskOutcome(index, False, "planning", result.reason, seconds, 0, timed_out)
    state = task.init
    for action in result.actions[:max_steps]:
        state = simulate(state, action)
    ok = goal_holds(state, task.goal, expert)
    return TaskOutcome(
        index,
        ok,
        "" if ok else "execution",
        "" if ok else "plan executed but the expert says the goal does not hold",
        seconds,
        len(result.actions),
        timed_out,
        plan_steps(result.sketch),
        [action_json(a) for a in result.actions],
    )


def summarize(outcomes: Sequence[TaskOutcome]) -> EvaluationSummary:
    """The counts of an evaluation whose tasks came out as ``outcomes``."""
    return EvaluationSummary(
        tasks=len(outcomes),
        solved=sum(o.solved for o in outcomes),
        planning_failures=sum(o.failure == "planning" for o in outcomes),
        execution_failures=sum(o.failure == "execution" for o in outcomes),
        median_task_s=statistics.median(o.seconds for o in outcomes) if outcomes else 0.0,
        outcomes=list(outcomes),
        timeouts=sum(o.timed_out for o in outcomes),
    )


def evaluate(
    planner: BilevelPlanner,
    tasks: Sequence[Task],
    *,
    simulate: Simulator,
    expert: Interpretation,
    seed: int,
    max_steps: int,
    on_task: Callable[[TaskOutcome], None] | None = None,
) -> EvaluationSummary:
    """Solve each task with ``planner`` and judge the executed plan with the expert."""
    outcomes: list[TaskOutcome] = []
    for i, task in enumerate(tasks):
        outcome = judge(
            planner, task, i, simulate=simulate, expert=expert, seed=seed, max_steps=max_steps
        )
        outcomes.append(outcome)
        if on_task is not None:
            on_task(outcome)
    return summarize(outcomes)
