"""The default planner: pyperplan's parser, grounder and LM-cut heuristic, run in-process.

Running in-process keeps a PickPlace1D-sized task around a millisecond (no subprocess, no
files: pyperplan's parser reads the PDDL strings directly). The search is our own A*
*generator* over pyperplan's grounded task rather than ``pyperplan.search.astar_search``,
because that stops at the first goal, while the bilevel planner wants several abstract plans
to try. With ``max_plans=1`` the generator is plain A* with a closed list.

Plans do not depend on the process's hash seed. pyperplan grounds over sets of strings,
so its operator list comes out in an order that follows ``PYTHONHASHSEED``, and so do
its states' facts and LM-cut's tie-breaks; A* breaks ties between equally good plans by
that order. :func:`_canonical` therefore rebuilds each grounded task with its operators
sorted by name and each fact replaced by its index among the task's facts sorted by name
(an int hashes to itself), every set built in sorted order; :class:`_LmCut` takes each cut
in order of operator name, where pyperplan's takes a set of objects hashed by address.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Iterator

from pyperplan.grounding import ground
from pyperplan.heuristics.lm_cut import LmCutHeuristic
from pyperplan.pddl.parser import Parser
from pyperplan.search.searchspace import SearchNode, make_child_node, make_root_node
from pyperplan.task import Operator, Task

from apl.planning.clock import Clock
from apl.planning.planner import PlanResult, PlanStatus, PlanStream, solve_by_streaming

_INF = float("inf")


class _Search:
    """A* over path nodes that yields every goal node it pops, cheapest (by f) first.

    Three rules keep the plans distinct, useful and the search finite:

    * goal nodes are yielded and never expanded, so no plan is a prefix of another;
    * a successor whose state is already on its own path is dropped (loop-free plans);
    * a state is expanded at most ``max_plans`` times (the k-shortest-paths bound), so the
      search is finite; if it exhausts without a plan, the task has none.

    Because each path is pushed at most once, popped goal nodes are distinct plans. LM-cut
    is admissible, so plans come out in non-decreasing length. The clock is checked on every
    pop; ``timed_out`` says whether the search stopped for that reason.
    """

    def __init__(
        self, task: Task, max_plans: int, clock: Clock, max_work: int | None = None
    ) -> None:
        self.task = task
        self.max_plans = max_plans
        self.clock = clock
        self.max_work = max_work
        self.heuristic = _LmCut(task)
        self.h_cache: dict[frozenset[int], float] = {}
        self.nodes_expanded = 0
        self.nodes_generated = 0
        self.work = 0
        self.timed_out = False
        self.out_of_work = False

    def _h(self, node: SearchNode) -> float:
        # LM-cut depends on the state only; tree search meets the same state often.
        value = self.h_cache.get(node.state)
        if value is None:
            value = self.h_cache[node.state] = self.heuristic(node)
            self.work += len(self.task.operators)
        return value

    def plans(self) -> Iterator[list[str]]:
        root = make_root_node(self.task.initial_state)
        h_root = self._h(root)
        if h_root == _INF:
            return
        ties = itertools.count()
        frontier: list[tuple[float, float, int, SearchNode]] = [(h_root, h_root, 0, root)]
        expansions: dict[frozenset[int], int] = {}
        while frontier:
            if self.clock.expired():
                self.timed_out = True
                return
            if self.max_work is not None and self.work > self.max_work:
                self.out_of_work = True
                return
            _, _, _, node = heapq.heappop(frontier)
            if self.task.goal_reached(node.state):
                yield [op.name for op in node.extract_solution()]
                continue
            count = expansions.get(node.state, 0)
            if count >= self.max_plans:
                continue
            expansions[node.state] = count + 1
            self.nodes_expanded += 1
            on_path = _path_states(node)
            for op, succ in self.task.get_successor_states(node.state):
                if succ in on_path:
                    continue
                if self.max_work is not None and self.work > self.max_work:
                    break  # the next pop stops the search
                child = make_child_node(node, op, succ)
                h = self._h(child)
                if h == _INF:
                    continue
                self.nodes_generated += 1
                heapq.heappush(frontier, (child.g + h, h, next(ties), child))


def _path_states(node: SearchNode | None) -> set[frozenset[int]]:
    states = set()
    while node is not None:
        states.add(node.state)
        node = node.parent
    return states


def _ground(domain: str, problem: str) -> Task:
    parser = Parser(None)
    parser.domInput = domain
    dom = parser.parse_domain(read_from_file=False)
    parser.probInput = problem
    return _canonical(ground(parser.parse_problem(dom, read_from_file=False)))


def _canonical(task: Task) -> Task:
    """``task`` with its operators in order of name and each fact an int, its index among
    the task's facts in order of name; every set is built in that order.

    An int hashes to itself, so a set of facts iterates in an order that depends only on
    its facts and the order they were added in, whatever the hash seed; so do the states
    A* reaches from these sets, and LM-cut's lists of facts and operators. Operator names
    stay the ground actions' names, ``(pick robby b0)``: plans are made of them.
    """
    index = {fact: i for i, fact in enumerate(sorted(task.facts))}

    def facts(names: frozenset[str]) -> frozenset[int]:
        return frozenset(sorted(index[name] for name in names))

    operators = [
        Operator(op.name, facts(op.preconditions), facts(op.add_effects), facts(op.del_effects))
        for op in sorted(task.operators, key=lambda op: op.name)
    ]
    return Task(
        task.name, facts(task.facts), facts(task.initial_state), facts(task.goals), operators
    )


class _LmCut(LmCutHeuristic):
    """pyperplan's LM-cut on a :func:`_canonical` task, with ties broken by name.

    Two changes to pyperplan's: the fact that stands for an empty precondition is an int
    (-1) as the task's facts are, so that no string's hash orders the start state; and each
    cut is a list in order of operator name, where pyperplan iterates a set of operator
    objects, hashed by address, to seed the next cut's hmax propagation (and formats each
    cut operator for a debug log line on every call, which this skips).
    """

    always_true = -1

    def __call__(self, node: SearchNode) -> float:
        state = node.state
        goal = self.relaxed_facts[self.explicit_goal]
        self.dead_end = True
        self.compute_hmax(state, True)
        if goal.hmax_value == _INF:
            return _INF
        value = 0.0
        while goal.hmax_value != 0:
            self.goal_plateau.clear()
            self.compute_goal_plateau(self.explicit_goal)
            cut = sorted(self.find_cut(state), key=lambda op: op.name)
            cost = min(op.cost for op in cut)
            value += cost
            for op in cut:
                op.cost -= cost
            self.compute_hmax_from_last_cut(state, cut)
        return _INF if self.dead_end else value


class PyperplanPlanner:
    """A* with LM-cut on pyperplan's grounding; several plans in order of length on request.

    ``max_work`` bounds the search by work, not time: the search stops (status BUDGET)
    once its LM-cut evaluations times the task's ground operators exceed it, a count
    proportional to the heuristic's cost, which is nearly all of the search's. None: no
    bound but the timeout. See :class:`apl.plugins.planners.portfolio.PortfolioPlanner`.
    """

    name = "pyperplan"
    multi_plan = True

    def __init__(self, max_work: int | None = None) -> None:
        if max_work is not None and max_work < 1:
            raise ValueError(f"max_work must be at least 1 or None, got {max_work}")
        self.max_work = max_work

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        """Ground, then take the first ``max_plans`` plans the A* generator yields in time."""
        return solve_by_streaming(
            self.stream(domain, problem, max_plans=max_plans, timeout=timeout)
        )

    def stream(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanStream:
        """What :meth:`solve` finds, each plan handed over as the A* generator yields it."""
        if max_plans < 1:
            raise ValueError(f"max_plans must be at least 1, got {max_plans}")
        start = time.perf_counter()
        clock = Clock(timeout)
        try:
            task = _ground(domain, problem)
        except Exception as err:  # pyperplan raises many types on bad PDDL; all mean ERROR
            return PlanResult(
                PlanStatus.ERROR,
                message=f"pyperplan cannot parse or ground the task: {type(err).__name__}: {err}",
                metrics={"plan_time_s": time.perf_counter() - start},
            )
        search = _Search(task, max_plans, clock, self.max_work)

        def metrics() -> dict[str, float]:
            return {
                "plan_time_s": time.perf_counter() - start,
                "nodes_expanded": search.nodes_expanded,
                "nodes_generated": search.nodes_generated,
                "operators": len(task.operators),
                "work": search.work,
            }

        plans = []
        for plan in itertools.islice(search.plans(), max_plans):
            plans.append(plan)
            yield plan, metrics()
        if plans:
            return PlanResult(PlanStatus.SOLVED, plans=plans, metrics=metrics())
        if search.timed_out:
            message = f"no plan within {clock.spent()}"
            return PlanResult(PlanStatus.TIMEOUT, metrics=metrics(), message=message)
        if search.out_of_work:
            return PlanResult(
                PlanStatus.BUDGET,
                metrics=metrics(),
                message=f"no plan within a search budget of {self.max_work} (max_work)",
            )
        return PlanResult(
            PlanStatus.UNSOLVABLE,
            metrics=metrics(),
            message="search space exhausted without a plan",
        )
