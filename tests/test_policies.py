"""Query policies, explorers and experts, each on interpretations whose entropies are known.

The interpretations here are real :class:`LearnedInterpretation` objects over real
PickPlace1D states, behind apl's own :class:`CheckedClassifier` guard; only the classifier
plugin inside is a fixture (:class:`Probe`), whose P(true) is a function of its input rows
that the test chooses, so every atom's entropy is known in advance.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest

from apl.abstraction import abstract, all_ground_atoms
from apl.config import (
    APPROACHES,
    MATCHED_RANDOM_QUERY_P,
    PAPER_RANDOM_QUERY_P,
    LearnConfig,
)
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import (
    BLOCKS,
    COVERS,
    HAND_EMPTY,
    HOLDING,
    PICK_PLACE,
    ROBOT_OBJ,
    TARGETS,
)
from apl.expert import OracleExpert
from apl.explore.explorers import Glib, Lookahead, lookahead
from apl.explore.query import AskAll, AskNone, AskRandomly, EntropyQuery
from apl.human import ANSWERS_FILE, HumanExpert, state_key
from apl.learner import WorldView
from apl.learning.classifier import CheckedClassifier, FloatArray
from apl.learning.dataset import AtomDataset
from apl.learning.features import features
from apl.learning.interpretation import LearnedInterpretation, binary_entropy
from apl.learning.models import Models
from apl.loop import Run, build, explorer_context
from apl.operators import GroundOperator, Operator
from apl.planning.bilevel import BilevelPlanner, BilevelResult, Simulator
from apl.registry import Registry
from apl.results import cell_name
from apl.structs import Action, Array, GroundAtom, Object, Predicate, State, Task

REGISTRY = Registry.discover(use_env=False)
DOMAIN = PickPlace1D()
PREDICATES = DOMAIN.predicates
ProbaFn = Callable[[FloatArray], FloatArray]


class Probe:
    """A classifier plugin whose P(true) is ``p_true(X)``, a function the test chooses;
    ``fit`` learns nothing, so the probabilities (and entropies) are known in advance."""

    def __init__(self, p_true: ProbaFn) -> None:
        self.p_true = p_true

    def fit(self, X: FloatArray, y: np.ndarray) -> Probe:
        return self

    def predict_proba(self, X: FloatArray) -> FloatArray:
        p = np.asarray(self.p_true(X), dtype=np.float64).reshape(-1)
        return np.column_stack([1.0 - p, p])


def probes(functions: Mapping[Predicate, ProbaFn]) -> LearnedInterpretation:
    """A learned interpretation whose classifiers are probes, fitted through apl's guard."""
    fitted = {}
    for pred, fn in functions.items():
        width = sum(t.dim for t in pred.types)
        checked = CheckedClassifier(Probe(fn), f"probe-{pred.name}")
        fitted[pred] = checked.fit(np.zeros((2, width)), np.array([0, 1]))
    return LearnedInterpretation(fitted)


def constant(p: float) -> ProbaFn:
    return lambda X: np.full(len(X), p)


def table(state: State, proba: Mapping[GroundAtom, float]) -> LearnedInterpretation:
    """P(true) of each atom of ``state`` as given, looked up by the atom's feature row."""
    rows: dict[Predicate, dict[bytes, float]] = {p: {} for p in PREDICATES}
    for atom, p in proba.items():
        rows[atom.predicate][features(state, [atom.objects])[0].tobytes()] = p

    def lookup(pred: Predicate) -> ProbaFn:
        return lambda X: np.array([rows[pred][row.tobytes()] for row in X])

    return probes({pred: lookup(pred) for pred in PREDICATES})


def hand_empty_state() -> State:
    """Both blocks on the table, hand empty (open fingers)."""
    return State(
        {
            BLOCKS[0]: [0.1, 0.1, 0.0],
            BLOCKS[1]: [0.9, 0.07, 0.0],
            TARGETS[0]: [0.4, 0.05],
            TARGETS[1]: [0.65, 0.03],
            ROBOT_OBJ: [0.5, 0.5, 1.0],
        }
    )


def binomial_bound(n: int, p: float, sds: float = 5.0) -> float:
    """How far a Binomial(n, p) count may stray from n p: 5 standard deviations, which a
    correct policy exceeds about once in 1.7 million draws of its seed (both sides)."""
    return sds * math.sqrt(n * p * (1 - p))


# -- the entropy policy ---------------------------------------------------------------------

#: P(true) and its entropy in nats, worked out by hand: -p ln p - (1 - p) ln(1 - p)
KNOWN = [(0.5, 0.6931), (0.02, 0.0980), (0.98, 0.0980), (0.3, 0.6109),
         (0.004, 0.0261), (0.999, 0.0079), (0.0, 0.0)]  # fmt: skip


def test_entropy_policy_asks_exactly_the_atoms_above_alpha() -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    assert len(atoms) == len(KNOWN) == 7
    rng = np.random.default_rng(0)
    for trial in range(20):  # the known probabilities dealt to the atoms in many orders
        order = rng.permutation(len(atoms)) if trial else np.arange(len(atoms))
        dealt = {atoms[i]: KNOWN[k] for k, i in enumerate(order)}
        interp = table(state, {a: p for a, (p, _) in dealt.items()})
        np.testing.assert_allclose(
            interp.entropy(state, atoms), [dealt[a][1] for a in atoms], atol=1e-4
        )
        for alpha, asked in [(0.05, {0.5, 0.02, 0.98, 0.3}), (0.02, {0.5, 0.02, 0.98, 0.3, 0.004}),
                             (0.65, {0.5}), (0.001, {p for p, _ in KNOWN} - {0.0})]:  # fmt: skip
            query = EntropyQuery(alpha)(state, atoms, interp, rng)
            assert query == [a for a in atoms if dealt[a][0] in asked], (alpha, dealt)


def test_entropy_policy_asks_nothing_of_a_confident_interpretation() -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    confident = probes({p: constant(0.995) for p in PREDICATES})  # H = 0.031 nats each
    assert EntropyQuery(0.05)(state, atoms, confident, np.random.default_rng(0)) == []
    unsure = probes({p: constant(0.9) for p in PREDICATES})  # H = 0.325
    assert EntropyQuery(0.05)(state, atoms, unsure, np.random.default_rng(0)) == atoms
    assert EntropyQuery(0.05)(state, [], unsure, np.random.default_rng(0)) == []
    with pytest.raises(ValueError, match="alpha"):
        EntropyQuery(0.7)


@pytest.mark.parametrize("approach", list(APPROACHES))
def test_each_approach_builds_the_query_policy_its_name_says(approach: str, tmp_path: Path) -> None:
    """The policy a run is built with, applied to the known entropies: the entropy policy
    at the config's α for the paper's Main and its explorer ablations, and the baselines."""
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    interp = table(state, {a: p for a, (p, _) in zip(atoms, KNOWN, strict=True)})
    above = {0.05: atoms[:4], 0.65: atoms[:1]}
    for alpha, expected in above.items():
        config = LearnConfig(approach=approach, alpha=alpha, random_query_p=1.0)
        policy = build(config, REGISTRY, tmp_path).query_policy
        query = policy(state, atoms, interp, np.random.default_rng(0))
        kind = APPROACHES[approach][1]
        want = {"entropy": expected, "all": atoms, "none": [], "random": atoms}[kind]
        assert query == want, (approach, alpha)


# -- ask randomly ---------------------------------------------------------------------------


@pytest.mark.parametrize("domain", ["pickplace1d", "two_rooms", "blocks"])
def test_ask_randomly_asks_at_the_rate_that_matches_mains_cost_in_its_domain(
    domain: str, tmp_path: Path
) -> None:
    """A run's Ask Randomly asks at its domain's matched rate unless the config names one;
    the paper's 0.03 is then a departure, named in the cell, and the matched rate is not."""
    config = LearnConfig(domain=domain, approach="ask-randomly")
    policy = build(config, REGISTRY, tmp_path).query_policy
    assert isinstance(policy, AskRandomly)
    assert policy.p == MATCHED_RANDOM_QUERY_P[domain] != PAPER_RANDOM_QUERY_P
    paper = config.replace(random_query_p=PAPER_RANDOM_QUERY_P)
    assert cell_name(paper) == "ask-randomly-random-query-p-0.03"
    at_paper = build(paper, REGISTRY, tmp_path).query_policy
    assert isinstance(at_paper, AskRandomly) and at_paper.p == PAPER_RANDOM_QUERY_P
    matched = config.replace(random_query_p=MATCHED_RANDOM_QUERY_P[domain])
    assert cell_name(matched) == "ask-randomly"


def test_ask_randomly_in_a_domain_without_a_matched_rate_asks_at_the_papers() -> None:
    assert LearnConfig(domain="lights", approach="ask-randomly").query_p == PAPER_RANDOM_QUERY_P


@pytest.mark.parametrize("p", [0.03, 0.3])
def test_ask_randomly_keeps_its_rate_for_every_atom_whatever_its_entropy(p: float) -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    interp = table(state, {a: q for a, (q, _) in zip(atoms, KNOWN, strict=True)})
    policy, rng, draws = AskRandomly(p), np.random.default_rng(1), 20_000
    per_atom = dict.fromkeys(atoms, 0)
    sizes = np.zeros(len(atoms) + 1, dtype=int)
    for _ in range(draws):
        query = policy(state, atoms, interp, rng)
        assert len(set(query)) == len(query) and set(query) <= set(atoms)
        sizes[len(query)] += 1
        for atom in query:
            per_atom[atom] += 1
    total = sum(per_atom.values())
    n = draws * len(atoms)
    assert abs(total - n * p) <= binomial_bound(n, p), total / n
    for atom, count in per_atom.items():  # zero-entropy atoms are asked as often as any
        assert abs(count - draws * p) <= binomial_bound(draws, p), (atom, count / draws)
    # each atom is drawn on its own: queries of no atom at all as often as (1 - p)^7 says
    none = (1 - p) ** len(atoms)
    assert abs(sizes[0] - draws * none) <= binomial_bound(draws, none)


def test_ask_randomly_at_its_ends_and_its_bounds() -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    interp = probes({p: constant(0.5) for p in PREDICATES})
    rng = np.random.default_rng(0)
    assert all(AskRandomly(0.0)(state, atoms, interp, rng) == [] for _ in range(200))
    assert all(AskRandomly(1.0)(state, atoms, interp, rng) == atoms for _ in range(200))
    assert AskAll()(state, atoms, interp, rng) == atoms
    assert AskNone()(state, atoms, interp, rng) == []
    with pytest.raises(ValueError, match="probability"):
        AskRandomly(1.5)


# -- lookahead ------------------------------------------------------------------------------


class RecordingLookahead(Lookahead):
    """Lookahead that keeps every trajectory it sampled, with the score it gave it."""

    def __init__(
        self, max_trajs: int, simulate: Simulator = DOMAIN.simulate, memoize: bool = False
    ) -> None:
        super().__init__(DOMAIN.controllers, simulate, max_trajs, max_horizon=2, memoize=memoize)
        self.sampled: list[tuple[list[Action], float]] = []

    def _trajectory(
        self,
        state: State,
        current: frozenset[GroundAtom],
        ground: Sequence[GroundOperator],
        atoms: Sequence[GroundAtom],
        models: Models,
        rng: np.random.Generator,
    ) -> tuple[list[Action], float]:
        actions, score = super()._trajectory(state, current, ground, atoms, models, rng)
        self.sampled.append((list(actions), score))  # a copy: the explorer pops its queue
        return actions, score


def varying() -> LearnedInterpretation:
    """True where the expert says so (so Pick and Place apply where they should), with a
    confidence that varies with the hand's and the blocks' poses; Covers is never true and
    its entropy grows as a block nears a target. Every state has its own entropy."""

    def hand_empty(X: FloatArray) -> FloatArray:
        return np.where(X[:, 2] > 0.5, 0.6 + 0.39 * X[:, 0], 0.4 - 0.39 * X[:, 0])

    def holding(X: FloatArray) -> FloatArray:
        held = (X[:, 2] < 0.5) & (X[:, 5] > 0.5)
        return np.where(held, 0.6 + 0.39 * X[:, 3], 0.4 - 0.39 * X[:, 3])

    def covers(X: FloatArray) -> FloatArray:
        return 0.45 * (1.0 - np.abs(X[:, 0] - X[:, 3]))

    return probes({HAND_EMPTY: hand_empty, HOLDING: holding, COVERS: covers})


def models_with(interp: LearnedInterpretation, dataset: AtomDataset | None = None) -> Models:
    return Models(PREDICATES, interp, DOMAIN.reference_operators(), dataset or AtomDataset())


def rescore(state: State, actions: Sequence[Action], interp: LearnedInterpretation) -> float:
    """Algorithm 1's score, worked out again: the summed entropy of every ground atom of
    every state the actions visit after the first."""
    atoms = all_ground_atoms(PREDICATES, state.objects)
    score = 0.0
    for action in actions:
        nxt = DOMAIN.simulate(state, action)
        assert not nxt.allclose(state), "a sampled action that changes nothing was kept"
        state = nxt
        score += float(interp.entropy(state, atoms).sum())
    return score


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_lookahead_executes_the_highest_entropy_trajectory_it_sampled(seed: int) -> None:
    state, interp = hand_empty_state(), varying()
    explorer = RecordingLookahead(30)
    rng = np.random.default_rng(seed)
    explorer.start(state, models_with(interp), rng)
    first = explorer.next_action(state, rng)
    assert len(explorer.sampled) == 30
    scores = []
    for actions, score in explorer.sampled:
        assert 1 <= len(actions) <= 2
        assert score == pytest.approx(rescore(state, actions, interp), rel=1e-9)
        scores.append(score)
    assert max(scores) - min(scores) > 0.05, "the trajectories should differ in entropy"
    best = explorer.sampled[int(np.argmax(scores))][0]
    assert [first, *explorer.queue] == best and len(best) == 2
    # the rest of the best trajectory is executed before lookahead samples again
    after = DOMAIN.simulate(state, best[0])
    assert explorer.next_action(after, rng) == best[1] and len(explorer.sampled) == 30


def repeating_samplers(models: Models) -> Models:
    """``models`` whose operators' samplers answer a (state, objects) they were asked
    before with the draw they gave then, so that the trajectories of one plan repeat steps,
    as Blocks' Pick and Stack (no parameters) do."""
    draws = np.random.default_rng(7)
    operators = []
    for op in models.operators:
        assert op.sampler is not None
        given: dict[tuple[object, ...], Array] = {}

        def sample(
            state: State, objects: Sequence[Object], rng: np.random.Generator, op: Operator = op,
            given: dict[tuple[object, ...], Array] = given,
        ) -> Array:  # fmt: skip
            key = (tuple(state[o].tobytes() for o in state), tuple(objects))
            if key not in given:
                assert op.sampler is not None
                given[key] = op.sampler(state, objects, draws)
            return given[key]

        operators.append(op.with_sampler(sample))
    return dataclasses.replace(models, operators=tuple(operators))


@pytest.mark.parametrize("seed", [0, 1])
def test_memoized_lookahead_samples_the_same_trajectories_simulating_each_step_once(
    seed: int,
) -> None:
    """A deterministic domain's lookahead (memoize, from ExplorerContext.deterministic)
    reuses a step another trajectory of the same plan took; what it samples, scores and
    executes is unchanged."""
    state = hand_empty_state()
    seen: dict[bool, tuple[list[tuple[list[Action], float]], list[Action], int, int]] = {}
    for memoize in (False, True):
        models = repeating_samplers(models_with(varying()))
        steps: list[tuple[object, ...]] = []

        def simulate(s: State, a: Action, steps: list[tuple[object, ...]] = steps) -> State:
            steps.append((tuple(s[o].tobytes() for o in s), a))
            return DOMAIN.simulate(s, a)

        explorer = RecordingLookahead(30, simulate, memoize)
        plan = explorer.plan(state, models, np.random.default_rng(seed))
        seen[memoize] = (explorer.sampled, plan, len(steps), len(set(steps)))
    (sampled, plan, calls, distinct), (memo_sampled, memo_plan, memo_calls, _) = seen.values()
    assert memo_sampled == sampled and memo_plan == plan and plan
    assert memo_calls == distinct < calls


@pytest.mark.parametrize(("noise", "memoize"), [(0.0, True), (0.1, False)])
def test_lookahead_memoizes_only_where_the_simulator_draws_no_randomness(
    noise: float, memoize: bool
) -> None:
    """PickPlace1D with transition noise draws from a generator at each step: the same
    action from the same state may end elsewhere, so its steps are never reused."""
    world = WorldView.of(PickPlace1D(transition_noise=noise))
    context = explorer_context(LearnConfig(), world, REGISTRY.create("planners", "pyperplan"))
    assert lookahead(context=context).memoize is memoize


def test_lookahead_takes_a_random_action_when_no_operator_applies() -> None:
    state = hand_empty_state()
    nothing_holds = probes({p: constant(0.2) for p in PREDICATES})
    explorer = RecordingLookahead(5)
    rng = np.random.default_rng(0)
    explorer.start(state, models_with(nothing_holds), rng)
    actions = [explorer.next_action(state, rng) for _ in range(20)]
    assert all(traj == [] for traj, _ in explorer.sampled) and len(explorer.sampled) == 100
    assert all(a is not None and a.controller == PICK_PLACE for a in actions)
    assert len({a.params for a in actions if a is not None}) == 20  # uniform draws


# -- GLIB -----------------------------------------------------------------------------------


class RecordingPlanner(BilevelPlanner):
    """The real bilevel planner (with pyperplan), keeping the goal of every task it is given."""

    goals: list[GroundAtom]

    def plan(self, task: Task, rng: np.random.Generator, name: str = "task") -> BilevelResult:
        (goal,) = task.goal
        self.goals.append(goal)
        return super().plan(task, rng, name)


def glib(goals: int) -> tuple[Glib, list[GroundAtom]]:
    tried: list[GroundAtom] = []

    def make_planner(models: Models) -> BilevelPlanner:
        planner = RecordingPlanner(
            domain_name=DOMAIN.name, types=DOMAIN.types, predicates=PREDICATES,
            operators=models.operators, interpretation=models.interpretation,
            simulate=DOMAIN.simulate, planner=REGISTRY.create("planners", "pyperplan"),
        )  # fmt: skip
        planner.goals = tried
        return planner

    return Glib(DOMAIN.controllers, make_planner, goals), tried


def labelled(positives: Mapping[Predicate, int], negatives: Mapping[Predicate, int]) -> AtomDataset:
    """A dataset with the given counts of positive and negative labels per predicate."""
    state = hand_empty_state()
    atom = {p: next(a for a in all_ground_atoms([p], state.objects)) for p in PREDICATES}
    data = AtomDataset()
    for pred in PREDICATES:
        for label, count in ((True, positives[pred]), (False, negatives[pred])):
            for _ in range(count):
                data.add(state, atom[pred], label)
    return data


#: Holding has the most labels but no positive one, so it is the most novel predicate
NOVELTY = labelled({COVERS: 3, HAND_EMPTY: 1, HOLDING: 0}, {COVERS: 1, HAND_EMPTY: 5, HOLDING: 9})
RANK = {HOLDING: 0, HAND_EMPTY: 1, COVERS: 3}


def test_glib_tries_its_babbled_goals_most_novel_first() -> None:
    """Nothing holds and no operator applies, so every goal fails and all are tried."""
    state = hand_empty_state()
    nothing_holds = probes({p: constant(0.2) for p in PREDICATES})
    explorer, tried = glib(goals=7)
    rng = np.random.default_rng(0)
    explorer.start(state, models_with(nothing_holds, NOVELTY), rng)
    explorer.next_action(state, rng)  # no plan is found: a random action
    assert sorted(tried) == sorted(all_ground_atoms(PREDICATES, state.objects))
    assert [a.predicate for a in tried] == [HOLDING, HOLDING, HAND_EMPTY] + [COVERS] * 4
    for seed in range(10):  # three goals babbled out of seven: still most novel first
        rng = np.random.default_rng(seed)
        explorer3, tried3 = glib(goals=3)
        explorer3.start(state, models_with(nothing_holds, NOVELTY), rng)
        explorer3.next_action(state, rng)
        assert len(set(tried3)) == 3
        ranks = [RANK[a.predicate] for a in tried3]
        assert ranks == sorted(ranks), tried3


def faithful(covers: ProbaFn | None = None) -> LearnedInterpretation:
    """The expert's interpretation of PickPlace1D, as probes with 0.95 confidence; with
    ``covers``, that probe for Covers instead."""

    def hand_empty(X: FloatArray) -> FloatArray:
        return np.where(X[:, 2] > 0.5, 0.95, 0.05)

    def holding(X: FloatArray) -> FloatArray:
        return np.where((X[:, 2] < 0.5) & (X[:, 5] > 0.5), 0.95, 0.05)

    def inside(X: FloatArray) -> FloatArray:
        pose, width, held, t_pose, t_width = X.T
        inside = (pose - width / 2 <= t_pose - t_width / 2) & (
            pose + width / 2 >= t_pose + t_width / 2
        )
        return np.where(inside & (held < 0.5), 0.95, 0.05)

    return probes({HAND_EMPTY: hand_empty, HOLDING: holding, COVERS: covers or inside})


def test_glib_executes_a_plan_to_the_most_novel_reachable_goal() -> None:
    state = hand_empty_state()
    interp = faithful()
    expert = DOMAIN.expert_interpretation()
    assert abstract(state, PREDICATES, interp) == abstract(state, PREDICATES, expert)
    explorer, tried = glib(goals=7)
    rng = np.random.default_rng(0)
    explorer.start(state, models_with(interp, NOVELTY), rng)
    first = explorer.next_action(state, rng)
    assert first is not None
    (goal,) = tried  # the first goal babbled, Holding, is reachable by one Pick
    assert goal.predicate == HOLDING and len(explorer.queue) == 0
    after = DOMAIN.simulate(state, first)
    assert goal in abstract(after, PREDICATES, expert)


def test_glib_goal_plans_end_by_their_sample_budget_not_the_clock() -> None:
    """GLIB's planner (the run's, from explorer_context) gets ``glib_max_samples`` samples
    a plan: a goal its sketches reach but no sample achieves (the interpretation says
    Covers holds nowhere, so a Place step never meets its subgoal) ends after exactly that
    many, well inside a generous clock, and is not counted as timed out."""
    config = LearnConfig(glib_max_samples=7, glib_timeout=60.0, max_samples=2000)
    pyperplan = REGISTRY.create("planners", "pyperplan")
    planner = explorer_context(config, WorldView.of(DOMAIN), pyperplan).make_planner(
        models_with(faithful(covers=constant(0.05)))
    )
    goal = frozenset({COVERS(BLOCKS[0], TARGETS[0])})
    result = planner.plan(Task(hand_empty_state(), goal), np.random.default_rng(0))
    assert not result.solved and result.metrics["sketches_tried"] >= 1
    assert result.metrics["samples"] == 7 and "timed_out" not in result.metrics, result


# -- experts --------------------------------------------------------------------------------


@pytest.mark.parametrize("noise", [0.0, 0.1, 0.35, 1.0])
def test_label_noise_flips_answers_at_its_rate(noise: float) -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    truth = abstract(state, PREDICATES, DOMAIN.expert_interpretation())
    assert 0 < len(truth) < len(atoms)  # true and false atoms both asked
    expert = OracleExpert(DOMAIN.expert_interpretation(), label_noise=noise, seed=3)
    rounds = 5000
    flipped = {True: 0, False: 0}
    for _ in range(rounds):
        answers = expert.answer(state, atoms)
        assert [a for a, _ in answers] == atoms
        for atom, label in answers:
            flipped[atom in truth] += label != (atom in truth)
    for is_true, count in flipped.items():  # flips do not depend on the answer's truth
        n = rounds * sum((a in truth) == is_true for a in atoms)
        assert abs(count - n * noise) <= binomial_bound(n, noise), (is_true, count / n)


def test_a_run_s_expert_flips_at_the_configured_label_noise(tmp_path: Path) -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)
    truth = abstract(state, PREDICATES, DOMAIN.expert_interpretation())
    expert = build(LearnConfig(label_noise=0.2), REGISTRY, tmp_path).expert
    rounds = 3000
    wrong = sum(
        label != (atom in truth)
        for _ in range(rounds)
        for atom, label in expert.answer(state, atoms)
    )
    n = rounds * len(atoms)
    assert abs(wrong - n * 0.2) <= binomial_bound(n, 0.2), wrong / n


def test_a_skipped_answer_is_left_out_and_stays_skipped(tmp_path: Path) -> None:
    state = hand_empty_state()
    atoms = all_ground_atoms(PREDICATES, state.objects)[:3]
    person = HumanExpert(tmp_path, stdin=io.StringIO("y\ns\nn\n"), stdout=io.StringIO())
    assert person.answer(state, atoms) == [(atoms[0], True), (atoms[2], False)]
    rows = [json.loads(line) for line in (tmp_path / ANSWERS_FILE).read_text().splitlines()]
    assert [r["label"] for r in rows] == [True, None, False]
    # a resumed run's expert reads the answers back: the skip stays a skip, nothing is asked
    silent = io.StringIO("")  # asking anything would end the input: KeyboardInterrupt
    again = HumanExpert(tmp_path, stdin=silent, stdout=io.StringIO())
    assert again.answer(state, atoms) == [(atoms[0], True), (atoms[2], False)]


def test_a_person_s_skipped_answers_stay_out_of_the_learner_s_dataset(tmp_path: Path) -> None:
    config = LearnConfig(approach="ask-all", transitions=3, eval_tasks=1, demos=10,
                         classifier="forest", sampler_iterations=50, max_trajs=5)  # fmt: skip
    run_dir = tmp_path / "run"
    parts = build(config, REGISTRY, run_dir)
    replies = io.StringIO("n\ns\ny\n" * 100)  # a person answering n, s, y, n, s, y, ...
    parts.expert = HumanExpert(run_dir, stdin=replies, stdout=io.StringIO())
    run = Run(config, run_dir, parts)
    run.start()
    initial = len(parts.learner.dataset)  # the expert's initial examples, not the person's
    run.explore()
    rows = [json.loads(line) for line in (run_dir / ANSWERS_FILE).read_text().splitlines()]
    assert len(rows) == replies.getvalue()[: replies.tell()].count("\n") >= 7
    answered = {(r["state"], r["atom"]): r["label"] for r in rows}
    skipped = {key for key, label in answered.items() if label is None}
    assert skipped and len(skipped) < len(answered)
    learned = parts.learner.dataset.examples[initial:]
    in_data = {(state_key(ex.state), repr(ex.atom)): ex.label for ex in learned}
    assert not skipped & set(in_data), "a skipped atom reached the dataset"
    assert in_data == {key: label for key, label in answered.items() if label is not None}


# -- the entropy the policies read ---------------------------------------------------------


def test_the_run_s_ensemble_is_ten_members_that_agree_on_its_data_and_differ_between(
    tmp_path: Path,
) -> None:
    """The paper's classifier (k = 10 MLPs, P(true) their mean), as a run builds it: every
    member right and sure on its labelled rows, the members apart between the classes."""
    make = build(LearnConfig(), REGISTRY, tmp_path).learner.classifier
    rng = np.random.default_rng(0)
    X = np.column_stack([np.r_[rng.uniform(0, 0.3, 20), rng.uniform(0.7, 1, 20)], np.zeros(40)])
    y = (X[:, 0] > 0.5).astype(np.int64)
    ensemble = make(0).fit(X, y)
    gap = np.column_stack([np.linspace(0.35, 0.65, 31), np.zeros(31)])
    members = ensemble.member_proba(np.vstack([X, gap]))
    assert members.shape == (10, 71)
    np.testing.assert_allclose(ensemble.predict_proba(gap)[:, 1], members[:, 40:].mean(axis=0))
    assert ((members[:, :40] > 0.5) == y).all(), "every member should fit the labelled rows"
    assert (binary_entropy(members[:, :40].mean(axis=0)) < 0.05).mean() >= 0.9
    assert binary_entropy(members[:, 40:].mean(axis=0)).max() > 0.3
    assert members[:, 40:].std(axis=0).max() > 0.05, "the members should disagree somewhere"
