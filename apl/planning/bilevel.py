"""Bilevel planning: abstract plans from a PDDL planner, refined by samplers in the simulator.

For a task, the initial state is abstracted, the operators and task are written as PDDL,
and the task planner is asked for up to ``n_abstract`` abstract plans. Each plan (a plan
sketch) gives a subgoal sequence by applying its ground operators' effects. Refinement
walks the sketch: at step i the ground operator's sampler proposes controller parameters,
the simulator runs them, and the step is accepted when every atom of subgoal i+1 holds in
the abstracted next state. A step gets ``n_samples`` tries; when they run out, refinement
backtracks and resamples the step before. The whole task has one budget of samples
(``max_samples``), and one of time as a safety net (see :class:`BilevelConfig`).

A sketch that does not refine is reported by the deepest step its refinement reached (a
:class:`PartialRefinement`: the actions of the steps before it, and the samples it drew),
in the failure's reason; the result keeps the deepest of all the task's sketches, for a
picture of how far planning got (``apl render --run``).

A step whose controller has no continuous parameters (Blocks' Pick and Stack) gets one try:
the simulator is deterministic, so its other tries would repeat the same action from the
same state. Tried ``n_samples`` times, each such step multiplied the backtracking: a
Blocks sketch whose 15th step could not pick a block (a neighbour put down in its way
eleven steps before) spent its whole 10 s resampling the parameterless steps between,
2,462 identical failed Picks, and never went back to the put-down (docs/domains.md).

Planners that return one plan (Fast Downward, command-line planners) give one sketch; those
that return several (pyperplan's A* generator, SymK's top-k) give up to ``n_abstract``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np

from apl.abstraction import Interpretation, abstract, goal_holds
from apl.config import MAX_SAMPLES
from apl.operators import GroundOperator, Operator, operators_by_name
from apl.pddl.writer import domain_pddl, pddl_name, problem_pddl
from apl.planning.clock import Clock
from apl.planning.distinct import distinct_parameters
from apl.planning.forbid import forbid_plans, original_name
from apl.planning.planner import PlanResult, PlanStatus, PlanStream, StreamingPlanner, TaskPlanner
from apl.structs import Action, GroundAtom, Object, Predicate, State, Task, Type


@dataclass(frozen=True)
class BilevelConfig:
    """The paper's planning settings (appendix): 8 sketches, 10 samples a step, 10 s a task;
    and apl's work budget, ``max_samples`` refinement samples per task.

    The paper bounds a task by its 10 s only. A limit in wall seconds makes a task's
    outcome depend on the machine's load (two runs of one seed, started together on two
    busy cores, solved different tasks); a limit in samples does not. So refinement stops
    after ``max_samples`` samples, and ``timeout`` is counted in CPU seconds of the
    planning (:mod:`apl.planning.clock`, with the wall clock as a safety net at a multiple
    of it); its firing is counted (``BilevelResult.metrics["timed_out"]``). The default,
    2,000, is where the paper's 10 s runs out on an idle machine here for PickPlace1D's
    cheapest samples (about 1 ms of sampler, simulator and classifier calls each; Blocks'
    are several times dearer), and far above what solved tasks use (docs/performance.md).
    """

    n_abstract: int = 8
    n_samples: int = 10
    timeout: float = 10.0
    max_samples: int = MAX_SAMPLES

    def __post_init__(self) -> None:
        if self.n_abstract < 1 or self.n_samples < 1 or self.max_samples < 1:
            raise ValueError("n_abstract, n_samples and max_samples must be at least 1")
        if not self.timeout > 0:
            raise ValueError(f"timeout must be positive, got {self.timeout}")


@dataclass(frozen=True)
class PartialRefinement:
    """How far the refinement of a sketch got before it failed: the actions that first
    refined its longest refined prefix, and how many samples, in all, the step after that
    prefix (the step that failed) drew."""

    sketch: list[GroundOperator]
    actions: list[Action]
    samples: int

    @property
    def step(self) -> int:
        """The index in the sketch of the step that failed."""
        return len(self.actions)

    def describe(self) -> str:
        """``step 2 of 3, PickPlace1(b0, rob, t0, t1): none of its 40 samples reached its
        subgoal``."""
        where = f"step {self.step + 1} of {len(self.sketch)}, {self.sketch[self.step]!r}"
        if not self.samples:
            return f"{where}: the budget ran out before it was sampled"
        if self.samples == 1:
            return f"{where}: its one sample did not reach its subgoal"
        return f"{where}: none of its {self.samples} samples reached its subgoal"


@dataclass
class BilevelResult:
    """A refined plan, or why there is none (and, where a sketch was tried, the deepest
    partial refinement of the task's sketches)."""

    solved: bool
    actions: list[Action] = field(default_factory=list)
    sketch: list[GroundOperator] = field(default_factory=list)
    reason: str = ""
    planner_status: PlanStatus | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    partial: PartialRefinement | None = None


Simulator = Callable[[State, Action], State]


class BilevelPlanner:
    """Plans for tasks of one domain with one set of operators, samplers and predicates."""

    def __init__(
        self,
        *,
        domain_name: str,
        types: Sequence[Type],
        predicates: Sequence[Predicate],
        operators: Sequence[Operator],
        interpretation: Interpretation,
        simulate: Simulator,
        planner: TaskPlanner,
        config: BilevelConfig = BilevelConfig(),
    ) -> None:
        self.domain_name = domain_name
        self.types = tuple(types)
        self.predicates = tuple(predicates)
        self.operators = tuple(operators)
        self.interpretation = interpretation
        self.simulate = simulate
        self.planner = planner
        self.config = config
        operators_by_name(self.operators)  # refuses two operators with one name
        #: the planner, where its sketches are refined as it finds them: one asked once
        #: for all of them (a single-plan planner is asked again per sketch instead)
        self._streaming: StreamingPlanner | None = (
            planner if planner.multi_plan and isinstance(planner, StreamingPlanner) else None
        )
        self.domain_text = domain_pddl(domain_name, self.types, self.predicates, self.operators)
        #: what the task planner is given: the operators with apl's grounding rule
        self._distinct = distinct_parameters(self.operators)
        self._planning_predicates = (*self.predicates, *self._distinct.predicates)
        self._planning_domain = domain_pddl(
            domain_name, self.types, self._planning_predicates, self._distinct.operators
        )

    def abstract(self, state: State) -> frozenset[GroundAtom]:
        return abstract(state, self.predicates, self.interpretation)

    def problem_text(self, task: Task, name: str = "task") -> str:
        init = self.abstract(task.init)
        return problem_pddl(self.domain_name, name, task.objects, init, task.goal)

    def plan(self, task: Task, rng: np.random.Generator, name: str = "task") -> BilevelResult:
        start = time.perf_counter()
        clock = Clock(self.config.timeout)
        init_atoms = self.abstract(task.init)
        if task.goal <= init_atoms:
            return BilevelResult(True, reason="goal holds initially", metrics={"total_s": 0.0})
        if not self.operators:
            return BilevelResult(False, reason="no operators to plan with")
        metrics: dict[str, float] = {"task_plan_s": 0.0, "sketches_tried": 0.0, "samples": 0.0}
        reasons: list[str] = []
        partials: list[PartialRefinement] = []
        tried: list[list[GroundOperator]] = []
        status: PlanStatus | None = None
        for plan in self._sketches(task, init_atoms, name, clock, tried, metrics):
            clock.children_s = metrics.get("planner_child_cpu_s", 0.0)
            if isinstance(plan, PlanResult):  # the planner failed: say how
                status = plan.status
                if status == PlanStatus.TIMEOUT:
                    metrics["timed_out"] = 1.0
                detail = f" ({plan.message})" if plan.message else ""
                reasons.append(f"task planner {self.planner.name}: {status.value}{detail}")
                break
            status = PlanStatus.SOLVED
            metrics["sketches_tried"] += 1
            try:
                sketch = self._parse_plan(plan, task.objects)
            except ValueError as err:
                reasons.append(str(err))
                break  # the planner is misbehaving: its other plans are not worth trusting
            if any(len(set(op.objects)) < len(op.objects) for op in sketch):
                # the planner was told not to (apl.planning.distinct); one that ignores it
                tried.append(sketch)
                reasons.append("sketch binds one object to two parameters of an operator")
                continue
            subgoals = _subgoals(init_atoms, sketch)
            if subgoals is None:
                reasons.append("sketch is not applicable under apl's operator semantics")
                continue
            if not task.goal <= subgoals[-1]:
                reasons.append("sketch does not reach the goal")
                continue
            budget = self.config.max_samples - int(metrics["samples"])
            actions, used = self._refine(
                task.init, sketch, subgoals, rng, clock, budget, partials.append
            )
            metrics["samples"] += used
            if actions is not None:
                metrics["total_s"] = time.perf_counter() - start
                return BilevelResult(True, actions, sketch, planner_status=status, metrics=metrics)
            tried.append(sketch)
            reasons.append(
                f"could not refine {' '.join(map(repr, sketch))}: {partials[-1].describe()}"
            )
            if metrics["samples"] >= self.config.max_samples:
                reasons.append(f"all {self.config.max_samples} refinement samples used")
                break
            if clock.expired():
                metrics["timed_out"] = 1.0
                reasons.append(f"timed out during refinement ({clock.spent()} used)")
                break
        metrics["total_s"] = time.perf_counter() - start
        deepest = max(partials, key=lambda p: p.step, default=None)
        return BilevelResult(
            False,
            reason="; ".join(reasons[-2:]),
            planner_status=status,
            metrics=metrics,
            partial=deepest,
        )

    def _sketches(
        self,
        task: Task,
        init_atoms: frozenset[GroundAtom],
        name: str,
        clock: Clock,
        tried: list[list[GroundOperator]],
        metrics: dict[str, float],
    ) -> Iterator[list[str] | PlanResult]:
        """Abstract plans, best first; a failed PlanResult ends the stream.

        A multi-plan planner is asked once for ``n_abstract`` plans. A single-plan planner
        is asked again after each failed sketch, on a task that forbids the ``tried`` ones.
        """
        calls = 1 if self.planner.multi_plan else self.config.n_abstract
        for call in range(calls):
            remaining = clock.left()
            if clock.expired():
                yield PlanResult(PlanStatus.TIMEOUT, message="no time left for another sketch")
                return
            init = init_atoms | self._distinct.init(task.objects)
            if call == 0:
                domain = self._planning_domain
                problem = problem_pddl(self.domain_name, name, task.objects, init, task.goal)
            else:
                compiled = forbid_plans(
                    self._distinct.operators, task.objects, init, task.goal, tried
                )
                domain = domain_pddl(
                    self.domain_name,
                    self.types,
                    [*self._planning_predicates, *compiled.predicates],
                    compiled.operators,
                )
                problem = problem_pddl(
                    self.domain_name, name, task.objects, compiled.init, compiled.goal
                )
            if self._streaming is not None:
                stream = self._streaming.stream(
                    domain, problem, max_plans=self.config.n_abstract, timeout=remaining
                )
                result = yield from _streamed(stream, metrics)  # its plans go by as found
            else:
                result = self._solve(domain, problem, remaining, metrics)
            if result.status != PlanStatus.SOLVED:
                yield result
                return
            if not result.plans:
                yield PlanResult(PlanStatus.ERROR, message="reported solved but gave no plan")
                return
            if self._streaming is None:
                yield from result.plans[: self.config.n_abstract]

    def _solve(
        self, domain: str, problem: str, timeout: float, metrics: dict[str, float]
    ) -> PlanResult:
        """One ``solve`` call, its time and metrics added to ``metrics``."""
        began = time.perf_counter()
        result = self.planner.solve(
            domain, problem, max_plans=self.config.n_abstract, timeout=timeout
        )
        metrics["task_plan_s"] += time.perf_counter() - began
        for key, value in result.metrics.items():
            metrics[f"planner_{key}"] = metrics.get(f"planner_{key}", 0.0) + float(value)
        return result

    def _parse_plan(self, plan: Sequence[str], objects: Sequence[Object]) -> list[GroundOperator]:
        """Ground operators from planner output; names match case-insensitively."""
        ops = {n.lower(): op for op in self.operators for n in (op.name, pddl_name(op.name))}
        objs = {pddl_name(o.name).lower(): o for o in objects}
        sketch = []
        for step in plan:
            tokens = step.strip().strip("()").lower().split()
            if not tokens:
                raise ValueError(f"planner returned an empty plan step {step!r}")
            try:
                # an operator's own name first: it may contain the copies' "__" itself
                op = ops.get(tokens[0]) or ops[original_name(tokens[0])]
                sketch.append(op.ground([objs[t] for t in tokens[1:]]))
            except (KeyError, ValueError) as err:
                raise ValueError(f"planner returned an unusable step {step!r}: {err}") from None
        return sketch

    def _refine(
        self,
        init: State,
        sketch: Sequence[GroundOperator],
        subgoals: Sequence[frozenset[GroundAtom]],
        rng: np.random.Generator,
        clock: Clock,
        budget: int,
        on_failure: Callable[[PartialRefinement], None] | None = None,
    ) -> tuple[list[Action] | None, int]:
        """Backtracking refinement with at most ``budget`` samples; returns the actions (or
        None) and the samples drawn. When the sketch does not refine, ``on_failure`` gets
        the deepest step reached."""
        n = len(sketch)
        states: list[State] = [init] + [init] * n
        actions: list[Action | None] = [None] * n
        tries = [0] * n
        limits = [self.config.n_samples if len(op.operator.controller.low) else 1 for op in sketch]
        #: whether subgoal i+1 holds in states[i] itself, once asked: a failed action leaves
        #: the state as it was, and asking the classifiers again gives the same answer
        stays: list[bool | None] = [None] * n
        #: the samples each step drew, and the first actions to reach the deepest step
        drawn = [0] * n
        prefix: list[Action] = []
        samples = 0
        i = 0

        def failed() -> tuple[None, int]:
            if on_failure is not None:
                on_failure(PartialRefinement(list(sketch), prefix, drawn[len(prefix)]))
            return None, samples

        while i < n:
            if tries[i] >= limits[i]:
                if i == 0:
                    return failed()
                tries[i] = 0
                i -= 1
                continue
            if samples >= budget or clock.expired():
                return failed()
            tries[i] += 1
            samples += 1
            drawn[i] += 1
            action = sketch[i].sample_action(states[i], rng)
            nxt = self.simulate(states[i], action)
            # subgoal ⊆ abstract(nxt), asking the classifiers about the subgoal's atoms only
            if nxt.allclose(states[i], atol=0.0):
                if stays[i] is None:
                    stays[i] = goal_holds(nxt, subgoals[i + 1], self.interpretation)
                holds = stays[i]
            else:
                holds = goal_holds(nxt, subgoals[i + 1], self.interpretation)
            if holds:
                actions[i] = action
                states[i + 1] = nxt
                if i + 1 < n:
                    stays[i + 1] = None
                i += 1
                if i > len(prefix) and i < n:
                    prefix = [a for a in actions[:i] if a is not None]
        return [a for a in actions if a is not None], samples


def _streamed(
    stream: PlanStream, metrics: dict[str, float]
) -> Generator[list[str], None, PlanResult]:
    """The plans of a streaming planner's one call, as they come; ``metrics`` gets the time
    spent in the planner and its metrics so far (so a search stopped early, once a sketch
    refined, reports the work it did), and the stream's result is returned."""
    while True:
        began = time.perf_counter()
        try:
            plan, so_far = next(stream)
        except StopIteration as done:
            metrics["task_plan_s"] += time.perf_counter() - began
            result: PlanResult = done.value
            metrics.update({f"planner_{k}": float(v) for k, v in result.metrics.items()})
            return result
        metrics["task_plan_s"] += time.perf_counter() - began
        metrics.update({f"planner_{k}": float(v) for k, v in so_far.items()})
        yield plan


def _subgoals(
    init: frozenset[GroundAtom], sketch: Sequence[GroundOperator]
) -> list[frozenset[GroundAtom]] | None:
    """The abstract states the sketch passes through, or None if a step is not applicable."""
    atoms = [init]
    for op in sketch:
        if not op.applicable(atoms[-1]):
            return None
        atoms.append(op.apply(atoms[-1]))
    return atoms
