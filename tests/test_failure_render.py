"""A task that does not plan says how far planning got: its reason names the step of the
sketch whose refinement failed, and the result keeps the deepest partial refinement of the
task's sketches, whose actions do reach the sketch's subgoals up to that step. The reason
in a run's log.txt, and ``apl render --run`` of such a task, are tested with the runs of
tests/test_cli_plans.py."""

from __future__ import annotations

import numpy as np

from apl.abstraction import abstract, goal_holds
from apl.domains.pickplace1d import PickPlace1D
from apl.evaluation import plan_task
from apl.planning.bilevel import BilevelConfig, BilevelResult, PartialRefinement
from apl.planning.oracle import oracle_planner
from apl.registry import Registry
from apl.structs import Task

REGISTRY = Registry.discover(use_env=False)


def _failures(budget: int, tasks: int = 10) -> list[tuple[Task, BilevelResult]]:
    domain = PickPlace1D()
    planner = oracle_planner(
        domain, REGISTRY.create("planners", "pyperplan"), BilevelConfig(max_samples=budget)
    )
    results = [
        (t, plan_task(planner, t, i, 0))
        for i, t in enumerate(domain.sample_tasks("test", tasks, 0))
    ]
    return [(t, r) for t, r in results if not r.solved]


def test_the_reason_names_the_step_whose_refinement_failed() -> None:
    failed = _failures(budget=5)
    assert failed, "five refinement samples should not solve every PickPlace1D task"
    for _, result in failed:
        partial = result.partial
        assert partial is not None
        where = (
            f"step {partial.step + 1} of {len(partial.sketch)}, {partial.sketch[partial.step]!r}"
        )
        assert f": {where}: " in result.reason
        assert "refinement samples used" in result.reason


def test_the_partial_refinement_reaches_the_subgoals_before_the_failed_step() -> None:
    domain = PickPlace1D()
    expert = domain.expert_interpretation()
    deep = [(t, r) for t, r in _failures(budget=20, tasks=20) if r.partial and r.partial.step]
    assert deep, "some failed task should get past its sketch's first step"
    for task, result in deep:
        assert result.partial is not None
        atoms, state = abstract(task.init, domain.predicates, expert), task.init
        for op, action in zip(result.partial.sketch, result.partial.actions, strict=False):
            atoms = op.apply(atoms)
            state = domain.simulate(state, action)
            assert goal_holds(state, atoms, expert)


def test_the_failed_steps_samples_are_counted() -> None:
    domain = PickPlace1D()
    planner = oracle_planner(domain, REGISTRY.create("planners", "pyperplan"), BilevelConfig())
    task = domain.sample_tasks("test", 1, 0)[0]
    sketch = planner.plan(task, np.random.default_rng(0)).sketch
    action = domain.controller("PickPlace").action([], [0.5])
    assert (
        PartialRefinement(sketch, [], 0)
        .describe()
        .endswith("the budget ran out before it was sampled")
    )
    last = f"step {len(sketch)} of {len(sketch)}, {sketch[-1]!r}"
    one = PartialRefinement(sketch, [action] * (len(sketch) - 1), 1).describe()
    assert one == f"{last}: its one sample did not reach its subgoal"
