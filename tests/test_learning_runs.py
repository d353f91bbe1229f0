"""Whole learning runs that must solve tasks: the suite fails when active learning breaks.

Each run is the loop as ``apl learn`` runs it, seeded, with real components throughout,
evaluated at its start and its end. Each bar sits below what this build's run measured
(docs/notes/2026-12-17-results-learning-runs-in-the-suite.md), with room for the rounding
of the platform's BLAS kernels, which pick themselves by CPU (tests/test_pinned_metrics.py,
docs/reproducing.md):

* PickPlace1D ``main``, seed 0, 90 transitions, 50 tasks: measured 50/50 at a query cost
  of 103 (this seed learns ``Covers`` between 60 and 75 transitions: a committed seed-0
  run solved only 4/50 at 30). Bar: 45/50. ``ask-all``'s query cost after 30 transitions:
  280, more than ``main`` asks in 90.
* Two Rooms ``main``, seed 0, 80 transitions, 20 tasks: 80, not 60, because at 60 the run
  is still learning and the kernels' rounding alone moves it across the bar (10/20 on an
  AMD EPYC of family 26, whose OpenBLAS runs its Haswell kernels; 17/20 on the same
  machine with ``OPENBLAS_CORETYPE=SkylakeX``). At 80 transitions the Haswell kernels
  measure 18/20 (query cost 644) and the SkylakeX kernels 15/20 (677), 4 of the first 5
  valid each. Bars: 12/20 (the start solves at most 2), and 2 of 5.
* Blocks ``main`` (slow tier), seed 1, 160 transitions, 20 tasks: bootstrap members learn
  Blocks later than members trained on every row, but on every seed (docs/results.md,
  "Bootstrap members"), and Blocks at 160 transitions is sensitive to the kernels'
  rounding: the measurements range from 16/20 (query cost 1,286, an AVX2 machine, torch's
  fits) to 10/20 (query cost 1,281, an AVX-512 AMD EPYC, numpy's fits;
  docs/notes/2026-12-21-performance-s19-numpy-fits.md). With the robot's ``fingers``
  feature 1 open and 0 closed (the default, the authors' values; docs/deviations.md), the
  AMD EPYC measures 10/20 (query cost 1,056) and 3 of the first 10 with valid reference
  plans; the seed is an unlucky one for that feature (seeds 0 and 2 measure 11/20 and
  16/20). Bars: 10/20, and 3 of the first 10 with valid reference plans (10 tasks, so that
  more plans are validated than the first 5 give).

The plans of the solved tasks are then checked against the *reference* domain: the states
an executed plan passes through, abstracted by the expert, must be a plan of the
reference operators that unified-planning's validator accepts, so a task counted solved
was solved by a sequence of real operator applications.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from apl.abstraction import AtomClassifier, abstract
from apl.config import LearnConfig
from apl.domain import Domain
from apl.learner import demonstrated_states
from apl.loop import Run, build, learned_planner
from apl.operators import ground_operators, typed_tuples
from apl.pddl.writer import pddl_name
from apl.planning.bilevel import BilevelConfig
from apl.planning.oracle import oracle_planner
from apl.registry import Registry
from apl.structs import Action, GroundAtom, State, Task
from apl.testing.planners import validate_plan

REGISTRY = Registry.discover(use_env=False)
#: tasks of 50 that PickPlace1D ``main`` must solve after 90 transitions (measured: 50)
MAIN_PP_SOLVED = 45
#: balanced accuracy of that run's Covers on the states of 30 test tasks' demonstrations
#: (measured 1.0: every one of those atoms right; demonstrations place blocks well inside
#: or well away from targets, so this guards a working Covers, not its boundary)
MAIN_PP_COVERS = 0.95
#: balanced accuracy of that run's Covers where errors are (atoms_near_the_covers_edge:
#: 30 test tasks, blocks within 0.04 of a target's edge). Measured 0.714; chance is 0.5.
#: The same measure gave 0.479 after the first episode (3 transitions) and 0.904 and 0.911
#: at 300 transitions (seeds 0, 1): at 90 the learned Covers still reaches past the edge
MAIN_PP_COVERS_NEAR_EDGE = 0.65


def _learn(tmp_path: Path, **config: Any) -> tuple[Path, list[dict[str, Any]]]:
    config.setdefault("eval_every", 1000)  # the initial and the final evaluation
    run_dir = tmp_path / f"{config['domain']}-{config['approach']}"
    learn = LearnConfig(**config)
    run = Run(learn, run_dir, build(learn, REGISTRY, run_dir))
    run.start()
    run.explore()
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return run_dir, [json.loads(line) for line in lines]


def reference_plan(domain: Domain, task: Task, actions: list[Action]) -> tuple[list[str], bool]:
    """The reference operators' plan that ``actions`` executes, read off the expert's
    abstraction of each state they pass through, and whether the expert says the goal
    holds at the end (the evaluation's verdict). A step that no reference operator explains
    (exactly its preconditions held, exactly its effects happened) is written as
    ``(unexplained)``, which no validator accepts."""
    expert = domain.expert_interpretation()
    ground = ground_operators(domain.reference_operators(), task.objects)
    state = task.init
    before = abstract(state, domain.predicates, expert)
    plan = []
    for action in actions:
        state = domain.simulate(state, action)
        after = abstract(state, domain.predicates, expert)
        if after != before:
            step = next(
                (
                    op
                    for op in ground
                    if op.operator.controller == action.controller
                    and op.applicable(before)
                    and op.apply(before) == after
                ),
                None,
            )
            if step is None:
                plan.append("(unexplained)")
            else:
                names = [step.name, *(o.name for o in step.objects)]
                plan.append(f"({' '.join(map(pddl_name, names))})")
        before = after
    return plan, task.goal <= before


def check_solved_plans_on_the_reference_domain(run_dir: Path, domain_name: str, n: int) -> int:
    """Plan the first ``n`` evaluation tasks with the run's models; the plan of every task
    solved (by the evaluation's standard: the expert says the goal holds after executing
    it) must be valid in the reference domain. Returns the number solved."""
    config = BilevelConfig()
    portfolio = REGISTRY.create("planners", "portfolio")
    domain, planner = learned_planner(run_dir, REGISTRY, portfolio, config)
    reference = oracle_planner(domain, REGISTRY.create("planners", "pyperplan"), config)
    solved = 0
    for i, task in enumerate(domain.sample_tasks("test", n, 0)):
        result = planner.plan(task, np.random.default_rng([0, i]))
        if not result.solved:
            continue
        plan, reached = reference_plan(domain, task, result.actions)
        if not reached:  # an execution failure, which the evaluation counts as such
            continue
        solved += 1
        assert validate_plan(reference.domain_text, reference.problem_text(task), plan), (
            domain_name,
            i,
            plan,
        )
    return solved


def test_main_on_pickplace1d_solves_tasks_asking_less_than_ask_all(tmp_path: Path) -> None:
    main_dir, main = _learn(
        tmp_path, domain="pickplace1d", approach="main", seed=0, transitions=90, eval_tasks=50
    )
    # Ask All's query cost only grows with the budget, so asking less in 90 transitions
    # than it asks in 30 is asking less than it would in 90 (a third of the test's time)
    _, ask_all = _learn(
        tmp_path, domain="pickplace1d", approach="ask-all", seed=0, transitions=30, eval_tasks=5
    )
    assert main[0]["solved"] <= 5  # the demonstrations alone leave the tasks to learning
    assert main[-1]["transitions"] == 90 and ask_all[-1]["transitions"] == 30
    assert main[-1]["solved"] >= MAIN_PP_SOLVED, main[-1]
    assert main[-1]["query_cost"] < ask_all[-1]["query_cost"], (main[-1], ask_all[-1])
    assert check_solved_plans_on_the_reference_domain(main_dir, "pickplace1d", 10) >= 8
    domain, planner = learned_planner(
        main_dir, REGISTRY, REGISTRY.create("planners", "pyperplan"), BilevelConfig()
    )
    covers = planner.interpretation[domain.predicate("Covers")]
    demonstrated = every_atom(demonstrated_states(domain, "test", 30, 0), domain, "Covers")
    accuracy = balanced_accuracy(domain, covers, demonstrated)
    assert accuracy >= MAIN_PP_COVERS, accuracy
    near = balanced_accuracy(domain, covers, atoms_near_the_covers_edge(domain, 30))
    assert near >= MAIN_PP_COVERS_NEAR_EDGE, near


def every_atom(
    states: Iterable[State], domain: Domain, predicate: str
) -> Iterator[tuple[State, GroundAtom]]:
    """Each ground atom of ``predicate`` in each of ``states``."""
    pred = domain.predicate(predicate)
    for state in states:
        for objects in typed_tuples(pred.types, state.objects):
            yield state, pred(*objects)


def atoms_near_the_covers_edge(
    domain: Domain, n_tasks: int, band: float = 0.04, draws: int = 20
) -> Iterator[tuple[State, GroundAtom]]:
    """``Covers(b, t)`` where it turns from true to false: in the initial states of
    ``n_tasks`` PickPlace1D test tasks, each block not in the hand moved, ``draws`` times
    per target, so that its edge lies within ``band`` of the target's edge (inside or
    outside, at random)."""
    rng = np.random.default_rng(0)
    covers = domain.predicate("Covers")
    for task in domain.sample_tasks("test", n_tasks, 0):
        init = task.init
        for block in init.objects_of(domain.type("block")):
            _, width, held = init[block]
            if held > 0.5:
                continue
            for target in init.objects_of(domain.type("target")):
                t_pose, t_width = init[target]
                for _ in range(draws):
                    state = init.copy()
                    offset = (width - t_width) / 2 + rng.uniform(-band, band)
                    state[block][0] = t_pose + rng.choice([-1.0, 1.0]) * offset
                    yield state, covers(block, target)


def balanced_accuracy(
    domain: Domain, learned: AtomClassifier, atoms: Iterable[tuple[State, GroundAtom]]
) -> float:
    """The mean of the true-positive and true-negative rates of a ``learned`` classifier
    against ``domain``'s expert on ``atoms`` (all of its predicate), each in its state
    (drawn from test tasks: held out, since a run learns from demo-split tasks and its
    own exploration). Accuracy alone would reward answering false: ``Covers`` is true in
    under a tenth of the atoms of demonstrated states."""
    expert = domain.expert_interpretation()
    hits = {True: 0, False: 0}
    totals = {True: 0, False: 0}
    for state, atom in atoms:
        label = bool(expert[atom.predicate](state, [atom.objects])[0])
        totals[label] += 1
        hits[label] += bool(learned(state, [atom.objects])[0]) == label
    return 0.5 * (hits[True] / totals[True] + hits[False] / totals[False])


@pytest.mark.slow  # about 2 minutes on an idle machine, 6 on a busy one
def test_main_on_two_rooms_solves_tasks(tmp_path: Path) -> None:
    run_dir, lines = _learn(
        tmp_path, domain="two_rooms", approach="main", seed=0, transitions=80, eval_tasks=20
    )
    assert lines[0]["solved"] <= 2 and lines[-1]["solved"] >= 12, lines[-1]
    assert check_solved_plans_on_the_reference_domain(run_dir, "two_rooms", 5) >= 2


@pytest.mark.slow  # about 2.5 minutes on an idle machine, 8 on a busy one
def test_main_on_blocks_solves_tasks(tmp_path: Path) -> None:
    run_dir, lines = _learn(
        tmp_path, domain="blocks", approach="main", seed=1, transitions=160, eval_tasks=20
    )
    assert lines[0]["solved"] == 0 and lines[-1]["solved"] >= 10, lines[-1]
    assert check_solved_plans_on_the_reference_domain(run_dir, "blocks", 10) >= 3
