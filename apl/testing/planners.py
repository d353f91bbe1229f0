"""``check_planner``: the conformance check every task planner plugin should pass.

In the spirit of scikit-learn's ``check_estimator``: small named sub-checks run the planner
on built-in PDDL tasks (a pick-and-place task with two optimal plans, an unsolvable one, a
malformed one, and a pigeonhole task too big to finish in a second) and check what the
:class:`~apl.planning.planner.TaskPlanner` contract promises. A failure raises
``AssertionError("check_planner[<subcheck>]: ...")``.

Plans are checked with unified-planning's ``sequential_plan_validator``; :func:`validate_plan`
is public so that other tests (bilevel planning) check their plans the same way.
"""

from __future__ import annotations

import re
import resource
import time
from collections.abc import Callable
from numbers import Real

from apl.planning.clock import WALL_FACTOR
from apl.planning.planner import PlanResult, PlanStatus, StreamingPlanner, TaskPlanner

DOMAIN = """(define (domain apl-check)
  (:requirements :strips :typing)
  (:types block target robot)
  (:predicates (hand-empty ?r - robot) (holding ?r - robot ?b - block)
               (loose ?b - block) (covers ?b - block ?t - target))
  (:action pick
    :parameters (?r - robot ?b - block)
    :precondition (and (hand-empty ?r) (loose ?b))
    :effect (and (holding ?r ?b) (not (hand-empty ?r)) (not (loose ?b))))
  (:action place
    :parameters (?r - robot ?b - block ?t - target)
    :precondition (holding ?r ?b)
    :effect (and (covers ?b ?t) (loose ?b) (hand-empty ?r) (not (holding ?r ?b)))))
"""

_OBJECTS = "(:objects robby - robot b0 b1 - block t0 t1 - target)"
_INIT = "(:init (hand-empty robby) (loose b0) (loose b1))"

#: two blocks to two targets: two optimal plans (either block first), four actions each
SOLVABLE = f"""(define (problem two-covers) (:domain apl-check)
  {_OBJECTS}
  {_INIT}
  (:goal (and (covers b0 t0) (covers b1 t1))))
"""

#: holding both blocks at once: reachable when deletes are ignored, so search must exhaust
UNSOLVABLE = f"""(define (problem two-in-hand) (:domain apl-check)
  {_OBJECTS}
  {_INIT}
  (:goal (and (holding robby b0) (holding robby b1))))
"""

MALFORMED = "(define (problem broken) (:domain apl-check) (:objects robby - robot"

#: generous for the slowest engine on these tiny tasks (SymK starts in ~0.5 s)
_TIMEOUT = 30.0
#: how many CPU seconds past a 1 s timeout a planner may use: process start-up, grounding
#: and unified-planning's ~1 s polling of anytime engines
_TIMEOUT_SLACK = 4.0


def pigeonhole(holes: int) -> tuple[str, str]:
    """``holes + 1`` pigeons into ``holes`` holes: unsolvable, with a factorial search space."""
    domain = """(define (domain pigeonhole)
  (:requirements :strips :typing)
  (:types pigeon hole)
  (:predicates (free ?h - hole) (unplaced ?p - pigeon) (placed ?p - pigeon)
               (in ?p - pigeon ?h - hole))
  (:action put
    :parameters (?p - pigeon ?h - hole)
    :precondition (and (free ?h) (unplaced ?p))
    :effect (and (in ?p ?h) (placed ?p) (not (free ?h)) (not (unplaced ?p)))))
"""
    pigeons = [f"p{i}" for i in range(holes + 1)]
    hs = [f"h{i}" for i in range(holes)]
    init = " ".join([f"(free {h})" for h in hs] + [f"(unplaced {p})" for p in pigeons])
    goal = " ".join(f"(placed {p})" for p in pigeons)
    problem = f"""(define (problem pigeonhole-{holes}) (:domain pigeonhole)
  (:objects {" ".join(pigeons)} - pigeon {" ".join(hs)} - hole)
  (:init {init})
  (:goal (and {goal})))
"""
    return domain, problem


_STEP = re.compile(r"\(\s*([^\s()]+(?:\s+[^\s()]+)*)\s*\)")


def plan_validator(domain: str, problem: str) -> Callable[[list[str]], bool]:
    """A function that says whether a plan (PDDL strings) solves ``problem``; parses once.

    Names are matched case-insensitively, as the planner contract allows planners to
    lower-case them. A step naming an unknown action or object, with the wrong number or
    types of arguments, or that is not ``(name arg ...)`` makes the plan invalid.
    """
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.environment import get_environment
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    env = get_environment()
    env.credits_stream = None
    env.error_used_name = False  # PDDL allows an object named like its type
    up_problem = PDDLReader(env).parse_problem_string(domain, problem)
    actions = {a.name.lower(): a for a in up_problem.actions}
    objects = {o.name.lower(): o for o in up_problem.all_objects}

    def valid(plan: list[str]) -> bool:
        steps = []
        for text in plan:
            match = _STEP.fullmatch(text.strip())
            if match is None:
                return False
            name, *args = match.group(1).lower().split()
            action = actions.get(name)
            if action is None or len(args) != len(action.parameters):
                return False
            if any(a not in objects for a in args):
                return False
            try:
                steps.append(ActionInstance(action, [objects[a] for a in args]))
            except Exception:  # unified-planning's type check: wrong argument types
                return False
        with PlanValidator(name="sequential_plan_validator") as validator:
            result = validator.validate(up_problem, SequentialPlan(steps))
        return bool(result.status == ValidationResultStatus.VALID)

    return valid


def validate_plan(domain: str, problem: str, plan: list[str]) -> bool:
    """Whether ``plan`` solves the PDDL ``problem``, by unified-planning's plan validator."""
    return plan_validator(domain, problem)(plan)


class _Checker:
    """Runs the sub-checks on one planner; each failure names its sub-check."""

    def __init__(self, planner: TaskPlanner) -> None:
        self.planner = planner
        self.check = ""

    def fail(self, message: str) -> AssertionError:
        return AssertionError(f"check_planner[{self.check}]: {self.planner!r}: {message}")

    def require(self, ok: bool, message: str) -> None:
        if not ok:
            raise self.fail(message)

    def solve(self, domain: str, problem: str, max_plans: int, timeout: float) -> PlanResult:
        try:
            result = self.planner.solve(domain, problem, max_plans=max_plans, timeout=timeout)
        except Exception as err:
            raise self.fail(f"solve raised {type(err).__name__}: {err}") from err
        self.result_types(result)
        self.require(
            result.status is PlanStatus.SOLVED or not result.plans,
            f"status {result.status.value} but {len(result.plans)} plans (plans need SOLVED)",
        )
        self.require(len(result.plans) <= max_plans, f"{len(result.plans)} plans > max_plans")
        if not self.planner.multi_plan:
            self.require(len(result.plans) <= 1, "multi_plan is False but >1 plan came back")
        distinct = {tuple(p) for p in result.plans}
        self.require(len(distinct) == len(result.plans), "the same plan came back twice")
        return result

    def result_types(self, result: PlanResult) -> None:
        self.require(isinstance(result, PlanResult), f"solve returned {type(result).__name__}")
        self.require(isinstance(result.status, PlanStatus), f"status {result.status!r}")
        self.require(isinstance(result.message, str), "message is not a str")
        for key, value in result.metrics.items():
            self.require(
                isinstance(key, str) and isinstance(value, Real) and not isinstance(value, bool),
                f"metric {key!r} = {value!r} is not a number",
            )
        for plan in result.plans:
            self.require(
                isinstance(plan, list) and all(isinstance(s, str) for s in plan),
                f"a plan is not a list of str: {plan!r}",
            )

    def solved(self, result: PlanResult, problem: str) -> None:
        self.require(
            result.status is PlanStatus.SOLVED and bool(result.plans),
            f"expected SOLVED with a plan, got {result.status.value}: {result.message}",
        )
        valid = plan_validator(DOMAIN, problem)
        for plan in result.plans:
            self.require(valid(plan), f"invalid plan {plan}")

    def run(self) -> None:
        for name, check in (
            ("interface", self.interface),
            ("solves", self.solves),
            ("max_plans", self.max_plans),
            ("multi_plan", self.multi_plan),
            ("unsolvable", self.unsolvable),
            ("bad_input", self.bad_input),
            ("timeout", self.timeout),
            ("stream", self.stream),
        ):
            self.check = name
            check()

    def interface(self) -> None:
        p = self.planner
        self.require(isinstance(getattr(p, "name", None), str) and bool(p.name), "needs a name")
        self.require(isinstance(getattr(p, "multi_plan", None), bool), "multi_plan not a bool")
        self.require(isinstance(p, TaskPlanner), "does not have TaskPlanner's solve")

    def solves(self) -> None:
        self.solved(self.solve(DOMAIN, SOLVABLE, 1, _TIMEOUT), SOLVABLE)

    def max_plans(self) -> None:
        self.solved(self.solve(DOMAIN, SOLVABLE, 2, _TIMEOUT), SOLVABLE)

    def multi_plan(self) -> None:
        if not self.planner.multi_plan:
            return
        result = self.solve(DOMAIN, SOLVABLE, 5, _TIMEOUT)
        self.solved(result, SOLVABLE)
        self.require(len(result.plans) > 1, f"asked for 5 plans, got {len(result.plans)}")
        lengths = [len(p) for p in result.plans]
        self.require(lengths == sorted(lengths), f"plans not best first (lengths {lengths})")

    def unsolvable(self) -> None:
        result = self.solve(DOMAIN, UNSOLVABLE, 2, _TIMEOUT)
        self.require(result.status is not PlanStatus.SOLVED, "claims to solve an unsolvable task")

    def bad_input(self) -> None:
        result = self.solve(DOMAIN, MALFORMED, 1, _TIMEOUT)
        self.require(result.status is PlanStatus.ERROR, f"malformed PDDL gave {result.status}")
        self.require(bool(result.message), "an ERROR result needs a message saying why")

    def timeout(self) -> None:
        """Returns near a 1 s timeout, counted as the limit counts: CPU seconds of this
        process and of the planner processes it waited for (:mod:`apl.planning.clock`), so
        the check holds on cores other processes keep busy. The wall clock bounds only a
        planner that blocks: past its own safety net (:data:`WALL_FACTOR` times the limit)."""
        cpu, wall = _cpu_s(), time.perf_counter()
        result = self.solve(*pigeonhole(10), 1, 1.0)
        cpu, wall = _cpu_s() - cpu, time.perf_counter() - wall
        self.require(cpu <= 1.0 + _TIMEOUT_SLACK, f"used {cpu:.1f} CPU s with a 1 s timeout")
        self.require(
            wall <= WALL_FACTOR + _TIMEOUT_SLACK,
            f"took {wall:.1f} s of wall clock with a 1 s timeout (the safety net is "
            f"{WALL_FACTOR:g} s)",
        )
        self.require(
            result.status in (PlanStatus.TIMEOUT, PlanStatus.UNSOLVABLE),
            f"a task too big for 1 s gave {result.status.value}: {result.message}",
        )

    def stream(self) -> None:
        """A streaming planner's stream yields, one by one, the plans solve returns."""
        if not isinstance(self.planner, StreamingPlanner):
            return
        for problem, max_plans in ((SOLVABLE, 3), (UNSOLVABLE, 2), (MALFORMED, 1)):
            whole = self.solve(DOMAIN, problem, max_plans, _TIMEOUT)
            stream = self.planner.stream(DOMAIN, problem, max_plans=max_plans, timeout=_TIMEOUT)
            yielded = []
            while True:
                try:
                    plan, metrics = next(stream)
                except StopIteration as done:
                    result = done.value
                    break
                self.require(isinstance(metrics, dict), "a streamed plan comes without metrics")
                yielded.append(plan)
            self.result_types(result)
            self.require(
                (result.status, result.plans, yielded) == (whole.status, whole.plans, whole.plans),
                f"the stream gave {result.status.value} with {yielded}, solve "
                f"{whole.status.value} with {whole.plans}",
            )


def _cpu_s() -> float:
    """CPU seconds of this process (every thread) and of its children it has waited for."""
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.process_time() + children.ru_utime + children.ru_stime


def check_planner(planner: TaskPlanner) -> None:
    """Run every sub-check on ``planner``; raise AssertionError naming the first that fails.

    Sub-checks: ``interface`` (name, multi_plan, solve), ``solves`` (a plan that validates),
    ``max_plans`` (never more plans than asked, no duplicates), ``multi_plan`` (a multi-plan
    planner gives >1 valid plan, best first), ``unsolvable`` (no plan for a task without
    one), ``bad_input`` (malformed PDDL gives ERROR with a message, not an exception) and
    ``timeout`` (returns within a few CPU seconds of a 1 s timeout), and for a streaming
    planner ``stream`` (its stream yields the plans ``solve`` returns, in order). Every result
    is also checked for types: a PlanStatus, lists of str, numeric metrics.
    """
    _Checker(planner).run()
