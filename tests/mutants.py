"""The mutation check: plant each fault in the method, and see the default tier catch it.

Each mutant is planted by monkeypatching at pytest start-up, in the test process only, so
no source file is ever edited (other people may be editing them). For each mutant this
runs the default-tier tests listed for it and reports the ones that fail; a mutant that
no listed test catches is a hole in the suite, and the exit code is 1. See tests/README.md.

Run all of them, or some::

    .venv/bin/python tests/mutants.py                 # every mutant (about 5 minutes)
    .venv/bin/python tests/mutants.py lookahead-worst ensemble-one-member
    .venv/bin/python tests/mutants.py --list
    .venv/bin/python tests/mutants.py --baseline      # first check the listed tests pass

How a mutant is applied (what the runner does): ``APL_MUTANT=NAME python -m pytest -p
mutants TESTS`` with this folder on ``PYTHONPATH``; ``pytest_configure`` below plants it
before any test module is imported. Tests that start their own ``apl`` processes do not
see a mutant, so only in-process tests are listed.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
ENV = "APL_MUTANT"


@dataclass(frozen=True)
class Mutant:
    fault: str
    plant: Callable[[], None]
    tests: tuple[str, ...]


# -- the mutants of the "done when" ----------------------------------------------------


def entropy_asks_all() -> None:
    from apl.explore.query import AskAll, EntropyQuery

    setattr(EntropyQuery, "__call__", AskAll.__call__)  # noqa: B010


def lookahead_worst() -> None:
    from apl.abstraction import abstract, all_ground_atoms
    from apl.explore.explorers import Lookahead
    from apl.learning.models import Models
    from apl.operators import ground_operators
    from apl.structs import Action, State

    def plan(self: Lookahead, state: State, models: Models, rng: np.random.Generator) -> Any:
        ground = ground_operators(models.operators, state.objects)
        atoms = all_ground_atoms(models.predicates, state.objects)
        start = abstract(state, models.predicates, models.interpretation)
        worst: list[Action] = []
        worst_score = np.inf
        for _ in range(self.max_trajs):
            actions, score = self._trajectory(state, start, ground, atoms, models, rng)
            if actions and score < worst_score:  # the mutation: < for >
                worst, worst_score = actions, score
        return worst

    setattr(Lookahead, "plan", plan)  # noqa: B010


def ensemble_one_member() -> None:
    """The run's ensemble is one MLP: k defaults to 1 instead of the paper's 10."""
    from apl.plugins.classifiers.neural import MLPEnsemble

    init = MLPEnsemble.__init__

    def one_member(self: MLPEnsemble, n_members: int = 1, **options: Any) -> None:
        init(self, n_members, **options)

    setattr(MLPEnsemble, "__init__", one_member)  # noqa: B010


def sampler_fits_skipped() -> None:
    """No sampler is learned: every operator samples uniformly within its bounds."""
    import apl.learner
    import apl.learning.sampler_learning as samplers

    def skipped(partitions: Sequence[Any], *args: Any, **kwargs: Any) -> list[Any]:
        return [part.operator.with_sampler(None) for part in partitions]

    samplers.learn_samplers = skipped
    apl.learner.learn_samplers = skipped


def sampler_one_step() -> None:
    """Every sampler fit stops after one Adam step (the samplers exist, untrained)."""
    import apl.learning.sampler_learning as samplers

    fit = samplers.fit_sampler

    def one_step(*args: Any, **kwargs: Any) -> Any:
        if len(args) > 4:
            args = (*args[:4], 1, *args[5:])
        else:
            kwargs["n_iter"] = 1
        return fit(*args, **kwargs)

    samplers.fit_sampler = one_step


def sketch_not_forbidden() -> None:
    """A single-plan planner is asked again on the same task: nothing is forbidden."""
    import apl.planning.bilevel as bilevel
    from apl.planning.forbid import ForbiddenTask

    def unchanged(operators: Any, objects: Any, init: Any, goal: Any, plans: Any) -> Any:
        return ForbiddenTask(list(operators), [], init, goal)

    bilevel.forbid_plans = unchanged


# -- more faults, from the leaky checks and untested behaviour -------------------------


def expert_plans_in_evaluation() -> None:
    """The evaluator's planner refines with the expert's interpretation: the expert leaks."""
    from apl.learning.interpretation import LearnedInterpretation
    from apl.loop import Run

    evaluate = Run._evaluate

    def leaky(self: Run) -> Any:
        learner = self.parts.learner
        planner = learner.planner

        def with_expert(*args: Any) -> Any:
            bilevel = planner(*args)
            bilevel.interpretation = self.parts.domain.expert_interpretation()
            return bilevel

        setattr(learner, "planner", with_expert)  # noqa: B010
        try:
            return evaluate(self)
        finally:
            delattr(learner, "planner")
            assert isinstance(learner.require_models().interpretation, LearnedInterpretation)

    setattr(Run, "_evaluate", leaky)  # noqa: B010


def glib_least_novel_first() -> None:
    import apl.explore.explorers as explorers

    def reversed_sort(items: Any, key: Any = None) -> list[Any]:
        return sorted(items, key=key, reverse=True)

    explorers.sorted = reversed_sort  # type: ignore[attr-defined]


def random_rate_off() -> None:
    """Ask Randomly asks at 1.2 p instead of p."""
    from apl.explore.query import AskRandomly

    ask = AskRandomly.__call__

    def more(self: AskRandomly, *args: Any) -> Any:
        p, self.p = self.p, self.p * 1.2
        try:
            return ask(self, *args)
        finally:
            self.p = p

    setattr(AskRandomly, "__call__", more)  # noqa: B010


def label_noise_off() -> None:
    """The oracle flips 0.9 times as often as its configured label noise."""
    from apl.expert import OracleExpert

    init = OracleExpert.__init__

    def less(self: OracleExpert, interpretation: Any, label_noise: float = 0.0, seed: int = 0):  # type: ignore[no-untyped-def]
        init(self, interpretation, label_noise * 0.9, seed)

    setattr(OracleExpert, "__init__", less)  # noqa: B010


def skip_becomes_false() -> None:
    """A person's skipped answer reaches the learner as the label false."""
    from apl.human import HumanExpert, state_key
    from apl.structs import GroundAtom, State

    answer = HumanExpert.answer

    def no_skips(self: HumanExpert, state: State, query: Sequence[GroundAtom]) -> Any:
        answer(self, state, query)
        key = state_key(state)
        return [(atom, bool(self.known[(key, repr(atom))])) for atom in query]

    setattr(HumanExpert, "answer", no_skips)  # noqa: B010


def place_never_happens() -> None:
    """PickPlace1D's place does nothing (the old partial-place test returned early)."""
    from apl.domains.pickplace1d import PickPlace1D
    from apl.domains.pickplace1d.world import held_block
    from apl.structs import Action, State

    simulate = PickPlace1D.simulate

    def stuck(self: PickPlace1D, state: State, action: Action) -> State:
        return state.copy() if held_block(state) is not None else simulate(self, state, action)

    setattr(PickPlace1D, "simulate", stuck)  # noqa: B010


P = "tests/test_policies.py::"
MUTANTS: dict[str, Mutant] = {
    "entropy-asks-all": Mutant(
        "the entropy policy asks every atom, as Ask All does",
        entropy_asks_all,
        (
            f"{P}test_entropy_policy_asks_exactly_the_atoms_above_alpha",
            f"{P}test_entropy_policy_asks_nothing_of_a_confident_interpretation",
            f"{P}test_each_approach_builds_the_query_policy_its_name_says",
        ),
    ),
    "lookahead-worst": Mutant(
        "lookahead executes the lowest-entropy trajectory it sampled",
        lookahead_worst,
        (f"{P}test_lookahead_executes_the_highest_entropy_trajectory_it_sampled",),
    ),
    "ensemble-one-member": Mutant(
        "the run's ensemble is one MLP (k = 1, not 10)",
        ensemble_one_member,
        (f"{P}test_the_run_s_ensemble_is_ten_members_that_agree_on_its_data_and_differ_between",),
    ),
    "sampler-fits-skipped": Mutant(
        "no sampler is learned: operators sample uniformly",
        sampler_fits_skipped,
        (
            "tests/test_learning.py::test_samplers_fit_their_data_and_round_trip",
            "tests/test_learning.py::test_learned_predicates_operators_and_samplers_solve_45_of_50",
        ),
    ),
    "sampler-one-step": Mutant(
        "every sampler fit stops after one Adam step",
        sampler_one_step,
        (
            "tests/test_learning.py::test_samplers_fit_their_data_and_round_trip",
            "tests/test_learning.py::test_learned_predicates_operators_and_samplers_solve_45_of_50",
        ),
    ),
    "sketch-not-forbidden": Mutant(
        "a failed sketch is not forbidden when a single-plan planner is asked again",
        sketch_not_forbidden,
        (
            "tests/test_bilevel.py::test_single_plan_planners_are_asked_again_with_failed_sketches_forbidden",
        ),
    ),
    "expert-plans-in-evaluation": Mutant(
        "the evaluator's planner refines with the expert's interpretation",
        expert_plans_in_evaluation,
        ("tests/test_loop.py::test_the_learner_sees_the_expert_only_through_answers",),
    ),
    "glib-least-novel-first": Mutant(
        "GLIB tries its babbled goals least novel first",
        glib_least_novel_first,
        (
            f"{P}test_glib_tries_its_babbled_goals_most_novel_first",
            f"{P}test_glib_executes_a_plan_to_the_most_novel_reachable_goal",
        ),
    ),
    "random-rate-off": Mutant(
        "Ask Randomly asks at 1.2 p",
        random_rate_off,
        (f"{P}test_ask_randomly_keeps_its_rate_for_every_atom_whatever_its_entropy",),
    ),
    "label-noise-off": Mutant(
        "the oracle flips answers at 0.9 times its label noise",
        label_noise_off,
        (
            f"{P}test_label_noise_flips_answers_at_its_rate",
            f"{P}test_a_run_s_expert_flips_at_the_configured_label_noise",
        ),
    ),
    "skip-becomes-false": Mutant(
        "a person's skipped answer reaches the dataset as false",
        skip_becomes_false,
        (
            f"{P}test_a_skipped_answer_is_left_out_and_stays_skipped",
            f"{P}test_a_person_s_skipped_answers_stay_out_of_the_learner_s_dataset",
        ),
    ),
    "place-never-happens": Mutant(
        "PickPlace1D's place does nothing",
        place_never_happens,
        ("tests/test_pickplace1d.py::test_pick_then_partial_place_gives_partial_overlap",),
    ),
}


def pytest_configure(config: Any) -> None:
    """Plant the mutant named in $APL_MUTANT (pytest loads this module with -p mutants)."""
    name = os.environ.get(ENV)
    if name:
        MUTANTS[name].plant()


def run(tests: Sequence[str], mutant: str | None) -> tuple[int, list[str], str]:
    """pytest on ``tests`` with ``mutant`` planted: exit code, failed test ids, last line."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT / "tests"), env.get("PYTHONPATH")]))
    env.pop(ENV, None)
    if mutant is not None:
        env[ENV] = mutant
    cmd = [sys.executable, "-m", "pytest", "-p", "mutants", "-p", "no:cacheprovider",
           "-q", "-rf", "--tb=no", *tests]  # fmt: skip
    done = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
    failed = re.findall(r"^FAILED (\S+)", done.stdout, flags=re.MULTILINE)
    lines = done.stdout.strip().splitlines()
    return done.returncode, failed, lines[-1] if lines else done.stderr.strip()[-300:]


def main(argv: Sequence[str]) -> int:
    if "--list" in argv:
        for name, mutant in MUTANTS.items():
            print(f"{name}: {mutant.fault}")
        return 0
    names = [a for a in argv if not a.startswith("--")] or list(MUTANTS)
    unknown = [n for n in names if n not in MUTANTS]
    if unknown:
        print(f"unknown mutant(s) {unknown}; --list names them", file=sys.stderr)
        return 2
    if "--baseline" in argv:
        tests = sorted({t for n in names for t in MUTANTS[n].tests})
        code, failed, last = run(tests, None)
        print(f"baseline (no mutant): {last}")
        if code != 0:
            print("the listed tests fail without a mutant:", *failed, sep="\n  ")
            return 1
    survivors = []
    for name in names:
        code, failed, last = run(MUTANTS[name].tests, name)
        caught = code == 1 and bool(failed)
        print(f"{name}: {'caught' if caught else 'SURVIVED'} ({last})")
        for test in failed:
            print(f"  fails: {test}")
        if not caught:
            survivors.append(name)
    if survivors:
        print(f"mutants no listed test catches: {', '.join(survivors)}")
    return 1 if survivors else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
