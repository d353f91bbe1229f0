"""Bilevel planning with the reference abstractions solves PickPlace1D, with valid plans."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest

from apl.abstraction import abstract, goal_holds
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import BLOCKS, COVERS, ROBOT_OBJ, TARGETS
from apl.evaluation import evaluate
from apl.operators import Operator, ground_operators
from apl.pddl.writer import domain_pddl, problem_pddl
from apl.planning.bilevel import BilevelConfig, BilevelPlanner
from apl.planning.clock import WALL_FACTOR
from apl.planning.distinct import distinct_parameters
from apl.planning.forbid import forbid_plans, original_name
from apl.planning.oracle import oracle_planner
from apl.planning.planner import PlanResult, PlanStatus, StreamingPlanner, TaskPlanner
from apl.registry import Registry
from apl.structs import Action, Controller, Object, Predicate, State, Task, Type, Variable
from apl.testing.planners import validate_plan

REGISTRY = Registry.discover(use_env=False)


def oracle(domain: PickPlace1D, planner: object, **config: float) -> BilevelPlanner:
    return oracle_planner(domain, planner, BilevelConfig(**config))  # type: ignore[arg-type]


# SymK (about a minute) in the slow tier: it returns several plans, as pyperplan does, and
# tests/test_planners.py checks it on its own; Fast Downward is the single-plan path
@pytest.mark.parametrize(
    "planner_name", ["pyperplan", "fast-downward", pytest.param("symk", marks=pytest.mark.slow)]
)
def test_reference_abstractions_solve_49_of_50_with_valid_plans(planner_name: str) -> None:
    domain = PickPlace1D()
    bilevel = oracle(domain, REGISTRY.create("planners", planner_name))
    tasks = domain.sample_tasks("test", 50, seed=0)
    summary = evaluate(
        bilevel,
        tasks,
        simulate=domain.simulate,
        expert=domain.expert_interpretation(),
        seed=0,
        max_steps=domain.max_eval_steps,
    )
    assert summary.solved >= 49, [o.reason for o in summary.outcomes if not o.solved]
    # every refined sketch is a valid plan of the emitted PDDL
    for i, task in enumerate(tasks[:20]):
        result = bilevel.plan(task, np.random.default_rng(i))
        if result.sketch:
            steps = [f"({op.name} {' '.join(o.name for o in op.objects)})" for op in result.sketch]
            assert validate_plan(bilevel.domain_text, bilevel.problem_text(task), steps)


class _Scripted:
    """A planner that returns fixed plans, to exercise the bilevel planner's own logic."""

    name = "scripted"
    multi_plan = False

    def __init__(self, result: PlanResult) -> None:
        self.result = result
        self.calls = 0

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        self.calls += 1
        return self.result


def _hand_empty_task() -> Task:
    """Both blocks on the table, hand empty, goal Covers(b0, t0)."""
    state = State(
        {
            BLOCKS[0]: [0.1, 0.1, 0.0],
            BLOCKS[1]: [0.9, 0.07, 0.0],
            TARGETS[0]: [0.4, 0.05],
            TARGETS[1]: [0.65, 0.03],
            ROBOT_OBJ: [0.5, 0.5, 1.0],
        }
    )
    return Task(state, frozenset({COVERS(BLOCKS[0], TARGETS[0])}))


@pytest.mark.parametrize(
    ("result", "reason"),
    [
        (PlanResult(PlanStatus.TIMEOUT), "timeout"),
        (PlanResult(PlanStatus.ERROR, message="exit code 3"), "exit code 3"),
        (PlanResult(PlanStatus.SOLVED, [["(teleport rob b0)"]]), "unusable step"),
        (PlanResult(PlanStatus.SOLVED, [["(place rob b0 t0)"]]), "not applicable"),
    ],
)
def test_planner_failures_are_planning_failures_with_a_reason(
    result: PlanResult, reason: str
) -> None:
    domain = PickPlace1D()
    task = _hand_empty_task()
    outcome = oracle(domain, _Scripted(result)).plan(task, np.random.default_rng(0))
    assert not outcome.solved
    assert reason in outcome.reason


class _Keeping:
    """Real Fast Downward (one plan a call), keeping each call's plan in apl's operator names."""

    name = "fast-downward"
    multi_plan = False

    def __init__(self) -> None:
        self.inner = REGISTRY.create("planners", "fast-downward")
        self.plans: list[tuple[str, ...]] = []

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        result = self.inner.solve(domain, problem, max_plans=max_plans, timeout=timeout)
        for plan in result.plans:
            steps = [step.strip("()").split() for step in plan]
            self.plans.append(tuple(" ".join([original_name(s[0]), *s[1:]]) for s in steps))
        return result


def test_single_plan_planners_are_asked_again_with_failed_sketches_forbidden() -> None:
    """A simulator in which nothing moves: no sketch refines, so each is forbidden in turn
    and the planner must come back with a plan it has not given before."""
    domain = PickPlace1D()
    task = _hand_empty_task()
    planner = _Keeping()
    bilevel = oracle_planner(domain, planner, BilevelConfig(n_abstract=3, timeout=60.0))
    bilevel.simulate = lambda state, action: state
    outcome = bilevel.plan(task, np.random.default_rng(0))
    assert not outcome.solved and "could not refine" in outcome.reason
    assert len(planner.plans) == 3
    first, *later = planner.plans
    assert first == ("pick rob b0", "place rob b0 t0")  # the shortest plan, asked first
    for i, plan in enumerate(later, 1):
        for earlier in planner.plans[:i]:  # neither a forbidden plan nor one extending it
            assert plan[: len(earlier)] != earlier, (plan, earlier)


def test_forbidding_removes_exactly_the_forbidden_plans() -> None:
    domain = PickPlace1D()
    task = _hand_empty_task()
    ops = domain.reference_operators()
    init = abstract(task.init, domain.predicates, domain.expert_interpretation())
    ground = {repr(g): g for g in ground_operators(ops, task.objects)}
    forbidden = [[ground["Pick(rob, b0)"], ground["Place(rob, b0, t0)"]]]
    compiled = forbid_plans(ops, task.objects, init, task.goal, forbidden)
    compiled_ground = ground_operators(compiled.operators, task.objects)

    def reaches(plan: list[str]) -> bool:
        """Is some sequence of compiled copies of these ground steps a solution?"""
        frontier = [compiled.init]
        for step in plan:
            frontier = [
                g.apply(s)
                for s in frontier
                for g in compiled_ground
                if repr(g).replace(g.name, original_name(g.name), 1) == step and g.applicable(s)
            ]
        return any(compiled.goal <= s for s in frontier)

    assert not reaches(["Pick(rob, b0)", "Place(rob, b0, t0)"])
    assert reaches(["Pick(rob, b0)", "Place(rob, b0, t1)", "Pick(rob, b0)", "Place(rob, b0, t0)"])
    extension = ["Pick(rob, b0)", "Place(rob, b0, t0)", "Pick(rob, b0)", "Place(rob, b0, t0)"]
    assert not reaches(extension)  # forbidden plans may not be extended either
    assert reaches(["Pick(rob, b1)", "Place(rob, b1, t1)", "Pick(rob, b0)", "Place(rob, b0, t0)"])
    assert not reaches([])


def test_the_planner_is_told_that_parameters_bind_distinct_objects() -> None:
    """A learned operator may leave a parameter free (early in a Blocks run, a Pick that
    adds Clear of any block). PDDL lets that parameter take the object another one has,
    which apl's grounding never does; told apl's rule, pyperplan returns only plans that
    bind distinct objects, and the cheapest of them first."""
    block = Type("block", ("x",))
    p, q = Predicate("P", (block,)), Predicate("Q", (block,))
    a, b = Variable("?a", block), Variable("?b", block)
    touch = Operator(
        "Touch",
        (a, b),
        frozenset({p.lifted(a)}),
        frozenset({q.lifted(b)}),
        frozenset({p.lifted(a)}),
        Controller("Touch", (block,), (), ()),
        (a,),
    )
    objects = [Object(f"b{i}", block) for i in range(3)]
    init, goal = frozenset({p(objects[0]), p(objects[1])}), frozenset({q(objects[0])})

    def plans(compiled: bool) -> list[list[list[str]]]:
        rule = distinct_parameters([touch] if compiled else [])
        ops = rule.operators if compiled else (touch,)
        domain = domain_pddl("d", [block], [p, q, *rule.predicates], ops)
        problem = problem_pddl("d", "t", objects, init | rule.init(objects), goal)
        result = REGISTRY.create("planners", "pyperplan").solve(
            domain, problem, max_plans=8, timeout=60.0
        )
        return [[step.strip("()").split()[1:] for step in plan] for plan in result.plans]

    assert [["b0", "b0"]] in plans(compiled=False)  # what PDDL alone allows
    # Touch(b0, b0) was the cheapest; with it gone, the one plan left (pyperplan drops
    # the Touches of other blocks as irrelevant to the goal)
    assert plans(compiled=True) == [[["b1", "b0"]]]


def test_a_hopeless_task_stops_at_its_sample_budget_not_at_the_clock(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Refinement that cannot succeed (nothing ever moves) stops after exactly
    ``max_samples`` samples over its sketches, with the clock far away, and says so; the
    outcome is the same however slow the machine is, since no wall-clock limit decided it.
    The classifiers are asked about the unchanged state once per sketch, not per sample."""
    asked: list[int] = []

    def counted(*args: object) -> bool:
        asked.append(1)
        return goal_holds(*args)  # type: ignore[arg-type]

    monkeypatch.setattr("apl.planning.bilevel.goal_holds", counted)
    domain = PickPlace1D()
    task = next(t for t in domain.sample_tasks("test", 20, seed=0) if len(t.goal) == 2)
    for budget in (37, 400):
        asked.clear()
        config = BilevelConfig(n_samples=1000, timeout=600.0, max_samples=budget)
        planner = oracle_planner(domain, REGISTRY.create("planners", "pyperplan"), config)
        planner.simulate = lambda state, action: state  # every action leaves the world as it is
        result = planner.plan(task, np.random.default_rng(0))
        assert not result.solved
        assert result.metrics["samples"] == budget
        assert "timed_out" not in result.metrics
        assert f"all {budget} refinement samples used" in result.reason
        assert len(asked) == result.metrics["sketches_tried"]


class _Whole:
    """A streaming planner seen through ``solve`` alone: every plan found before any is
    refined, as for a planner without ``stream``."""

    def __init__(self, planner: TaskPlanner) -> None:
        self.planner = planner
        self.name = planner.name
        self.multi_plan = planner.multi_plan

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        return self.planner.solve(domain, problem, max_plans=max_plans, timeout=timeout)


def test_streamed_sketches_are_refined_as_found_with_the_same_outcomes() -> None:
    """The portfolio streams pyperplan's plans: the bilevel planner refines each before
    the next is searched for, and stops the search once one refines. One sample per
    parametrised step makes first sketches fail, so later ones are searched for too."""
    domain = PickPlace1D()
    streaming = REGISTRY.create("planners", "portfolio")
    assert isinstance(streaming, StreamingPlanner)
    results = {}
    for planner in (streaming, _Whole(streaming)):
        bilevel = oracle(domain, planner, n_samples=1, max_samples=6, timeout=60.0)
        results[planner.name, isinstance(planner, StreamingPlanner)] = [
            bilevel.plan(task, np.random.default_rng(i))
            for i, task in enumerate(domain.sample_tasks("test", 12, seed=0))
        ]
    streamed, whole = results[("portfolio", True)], results[("portfolio", False)]
    for a, b in zip(streamed, whole, strict=True):
        assert (a.solved, a.actions, a.sketch, a.reason) == (
            b.solved,
            b.actions,
            b.sketch,
            b.reason,
        )
        assert (a.metrics["sketches_tried"], a.metrics["samples"]) == (
            b.metrics["sketches_tried"],
            b.metrics["samples"],
        )
        assert a.metrics["planner_nodes_expanded"] <= b.metrics["planner_nodes_expanded"]
    assert any(r.metrics["sketches_tried"] > 1 for r in whole), "no first sketch failed"
    assert sum(r.solved for r in whole) >= 3, "too few tasks refined to compare"
    work = [sum(r.metrics["planner_work"] for r in rs) for rs in (streamed, whole)]
    assert work[0] < work[1], work


def _sleepy(simulate: Callable[[State, Action], State], pause: float) -> Callable[..., State]:
    """``simulate`` that waits ``pause`` seconds first, as a process on loaded cores does."""

    def slow(state: State, action: Action) -> State:
        time.sleep(pause)
        return simulate(state, action)

    return slow


def test_time_spent_waiting_for_the_cores_does_not_count_against_a_task() -> None:
    """The task's limit is CPU seconds (apl.planning.clock): a task whose refinement waits
    longer than its timeout in all, as it would on busy cores, is solved as on an idle
    machine, with the same actions."""
    domain = PickPlace1D()
    task = next(t for t in domain.sample_tasks("test", 20, seed=0) if len(t.goal) == 2)
    planner = REGISTRY.create("planners", "pyperplan")
    idle = oracle(domain, planner, timeout=0.5).plan(task, np.random.default_rng(0))
    assert idle.solved and idle.metrics["samples"] >= 3
    waiting = oracle(domain, planner, timeout=0.5)
    waiting.simulate = _sleepy(domain.simulate, 0.25)
    start = time.perf_counter()
    result = waiting.plan(task, np.random.default_rng(0))
    assert time.perf_counter() - start > 0.5  # past the timeout on the wall clock
    assert result.solved and result.actions == idle.actions
    assert "timed_out" not in result.metrics


def test_the_wall_clock_still_stops_a_task_that_only_waits() -> None:
    """A task that waits without computing is stopped by the safety net, WALL_FACTOR times
    its limit, and its reason says so."""
    domain = PickPlace1D()
    task = next(t for t in domain.sample_tasks("test", 20, seed=0) if len(t.goal) == 2)
    planner = oracle(domain, REGISTRY.create("planners", "pyperplan"), timeout=0.05)
    planner.simulate = _sleepy(lambda state, action: state, 0.05)  # nothing ever moves
    start = time.perf_counter()
    result = planner.plan(task, np.random.default_rng(0))
    assert not result.solved and result.metrics["timed_out"] == 1.0
    assert "wall clock (the safety net)" in result.reason, result.reason
    assert time.perf_counter() - start < 0.05 * WALL_FACTOR + 1.0
