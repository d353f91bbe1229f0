"""Blocks learns: clean physics, sound operators and samplers, refinement that
does not burn its budget, and the expert's interpretation as a classifier plugin.

Each test failed before its fix; docs/domains.md ("Blocks: why it did not learn, and the
fixes") has the measurements behind them.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterator

import numpy as np
import pytest

from apl.abstraction import Interpretation, abstract, all_ground_atoms
from apl.domain import Domain
from apl.domains.blocks import Blocks
from apl.domains.blocks.world import ROBOT_OBJ, SYMBOLS
from apl.domains.pybullet_world.tabletop import BLOCK, ON
from apl.domains.two_rooms import TwoRooms
from apl.explore.explorers import random_action
from apl.learner import demonstrated_states, demonstrations
from apl.learning.classifier import CheckedClassifier, classifier_factory
from apl.learning.dataset import AtomDataset, Transition, new_classifier, train_classifiers
from apl.learning.features import features, input_width, relational_features
from apl.learning.operator_learning import equal_up_to_renaming, learn_operators
from apl.planning.bilevel import BilevelPlanner
from apl.planning.clock import Clock
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.registry import Registry
from apl.structs import Action, GroundAtom, Predicate, State

SEED = 0


@pytest.fixture(scope="module")
def blocks() -> Iterator[Blocks]:
    domain = Blocks()
    yield domain
    domain.close()


@pytest.fixture(scope="module")
def two_rooms() -> Iterator[TwoRooms]:
    domain = TwoRooms()
    yield domain
    domain.close()


def _random_exploration(domain: Domain, episodes: int, seed: int) -> list[Transition]:
    """Random actions from exploration tasks: every odd state the physics can reach."""
    rng = np.random.default_rng(seed)
    transitions = []
    for _ in range(episodes):
        state = domain.sample_task("explore", rng).init
        for _ in range(domain.horizon):
            action = random_action(domain.controllers, state, rng)
            nxt = domain.simulate(state, action)
            transitions.append(Transition(state, action, nxt))
            state = nxt
    return transitions


@pytest.mark.parametrize("name", ["blocks", "two_rooms"])
def test_exploration_under_the_expert_gives_the_reference_block_operators(
    name: str, request: pytest.FixtureRequest
) -> None:
    """Every block effect random exploration produces is one of the reference operators'
    (min_data = 1: even one transition would form an operator): a put-down over another
    block used to stack it (a second Stack under PutOnTable) or leave it leaning. Two
    Rooms shares the arm; its base and dial operators are left out (docs/domains.md)."""
    domain: Domain = request.getfixturevalue(name)
    arm = {SYMBOLS.pick.name, SYMBOLS.stack.name, SYMBOLS.put_on_table.name}
    transitions = [
        t
        for t in _random_exploration(domain, 100 if name == "blocks" else 200, SEED)
        if t.action.controller.name in arm
    ]
    parts = learn_operators(transitions, domain.predicates, domain.expert_interpretation(), 1)
    reference = [op for op in domain.reference_operators() if op.controller.name in arm]
    assert equal_up_to_renaming([p.operator for p in parts], reference)


def test_demonstrated_put_downs_spread_over_the_table(blocks: Blocks) -> None:
    """The PutOnTable sampler is fitted to the demonstrator's put-downs: they must cover
    the table, not a corner (31 of 44 went to the grid's first point, (0, 0))."""
    spots = [
        tuple(np.round(t.action.params, 2))
        for t in demonstrations(blocks, 50, SEED)
        if t.action.controller == SYMBOLS.put_on_table
    ]
    assert len(spots) >= 20
    assert Counter(spots).most_common(1)[0][1] <= 2
    uv = np.array(spots)
    assert uv.min(axis=0).max() < 0.25 and uv.max(axis=0).min() > 0.75


def test_a_step_without_parameters_is_tried_once(blocks: Blocks) -> None:
    """Refinement tries a parameterless controller once per state (the simulator is
    deterministic): ten tries per step multiplied backtracking into 10 s of identical
    failed Picks. A PutOnTable, then a Pick whose subgoal cannot hold: each of the 10
    put-downs is followed by at most one Pick (ten each before)."""
    state = blocks.sample_tasks("explore", 1, SEED)[0].init
    clear = [b for b in state.objects_of(BLOCK) if state[b][4] > 0.5]
    held = blocks.simulate(state, SYMBOLS.pick.action([ROBOT_OBJ, clear[0]], []))
    calls = Counter[str]()

    def simulate(s: State, a: Action) -> State:
        calls[a.controller.name] += 1
        return blocks.simulate(s, a)

    ops = {op.name: op for op in blocks.reference_operators()}
    planner = BilevelPlanner(
        domain_name="blocks",
        types=blocks.types,
        predicates=blocks.predicates,
        operators=list(ops.values()),
        interpretation=blocks.expert_interpretation(),
        simulate=simulate,
        planner=PyperplanPlanner(),
    )
    put = ops["PutOnTable"].ground([ROBOT_OBJ, clear[0]])
    pick = ops["Pick"].ground([ROBOT_OBJ, clear[1]])
    before = abstract(held, blocks.predicates, blocks.expert_interpretation())
    never = frozenset({SYMBOLS.holding(ROBOT_OBJ, clear[0])})  # Pick takes the other block
    rng = np.random.default_rng(SEED)
    actions, samples = planner._refine(
        held, [put, pick], [before, put.apply(before), never], rng, Clock(math.inf), 10**6
    )
    assert actions is None
    assert calls["PutOnTable"] == 10
    assert 1 <= calls["Pick"] <= 10
    assert samples == calls.total()


def test_the_expert_plugin_is_the_expert(blocks: Blocks) -> None:
    """``--classifier expert:blocks`` trains (from any labels) to the expert's own interpretation,
    recognising each predicate by the seed apl derives for it, for any run seed."""
    registry = Registry.discover(use_env=False)
    factory = classifier_factory(registry, "expert:blocks")
    states = [t.next_state for t in demonstrations(blocks, 5, SEED)]
    expert = blocks.expert_interpretation()
    data = AtomDataset()
    for pred in blocks.predicates:  # one label of each class, as no-explore has
        for state in states:
            atoms = abstract(state, [pred], expert)
            if atoms:
                data.add(state, next(iter(atoms)), True)
                break
        data.add(states[0], _false_atom(pred, states[0], expert), False)
    evaluation = [t.init for t in blocks.sample_tasks("test", 10, SEED)]
    for run_seed in (0, 7):
        learned = train_classifiers(data, blocks.predicates, factory, run_seed)
        for state in evaluation:
            assert abstract(state, blocks.predicates, learned) == abstract(
                state, blocks.predicates, expert
            )


def _false_atom(pred: Predicate, state: State, expert: Interpretation) -> GroundAtom:
    true = abstract(state, [pred], expert)
    return next(a for a in all_ground_atoms([pred], state.objects) if a not in true)


def test_relational_columns_are_the_argument_differences(blocks: Blocks) -> None:
    """A classifier's input for two arguments of one type ends with the first one's
    features minus the second's; arguments of different types get no such columns."""
    state = blocks.sample_tasks("explore", 1, SEED)[0].init
    a, b = state.objects_of(BLOCK)[:2]
    row = features(state, [(a, b)])[0]
    np.testing.assert_array_equal(row, np.concatenate([state[a], state[b], state[a] - state[b]]))
    assert input_width(ON.types) == row.size == 15
    data = AtomDataset()
    data.add(state, ON(a, b), False)
    data.add(state, SYMBOLS.holding(ROBOT_OBJ, a), False)
    np.testing.assert_array_equal(data.xy(ON)[0], row[None])
    holding = data.xy(SYMBOLS.holding)[0]
    assert holding.shape == (1, input_width(SYMBOLS.holding.types)) == (1, 9)
    np.testing.assert_array_equal(relational_features(holding, SYMBOLS.holding.types), holding)


def test_the_relational_columns_reach_the_plugin_min_max_scaled(blocks: Blocks) -> None:
    """The plugin sees a predicate's relational columns stretched to [0, 1] over its
    training rows (its own columns as they are), on fit and on every prediction; a
    predicate without such columns gets the factory's plugin unwrapped, and a warm copy
    keeps the wrapper and the first fit's scaling."""
    seen: list[np.ndarray] = []

    class Spy:
        warm_start = True

        def fit(self, X: np.ndarray, y: np.ndarray) -> Spy:
            seen.append(X)
            return self

        def predict_proba(self, X: np.ndarray) -> np.ndarray:
            seen.append(X)
            return np.full((len(X), 2), 0.5)

        def member_proba(self, X: np.ndarray) -> np.ndarray:
            seen.append(X)
            return np.full((3, len(X)), 0.5)

    def factory(seed: int) -> CheckedClassifier:
        return CheckedClassifier(Spy(), "spy")

    states = [t.next_state for t in demonstrations(blocks, 3, SEED)]
    data = AtomDataset()
    for state in states:
        for atom in all_ground_atoms([ON], state.objects):
            data.add(
                state, atom, bool(blocks.expert_interpretation()[ON](state, [atom.objects])[0])
            )
    X, y = data.xy(ON)
    classifier = new_classifier(factory, 0, ON.types).fit(X, y)
    fitted = seen[-1]
    np.testing.assert_array_equal(fitted[:, :10], X[:, :10])
    np.testing.assert_allclose(fitted[:, 10:].min(axis=0), 0.0)
    assert fitted[:, 10:].max() == pytest.approx(1.0)
    assert classifier.member_proba(X).shape == (3, len(X))
    np.testing.assert_allclose(seen[-1], fitted)
    classifier.predict_proba(X)
    np.testing.assert_allclose(seen[-1], fitted)
    warm = classifier.warm_copy()
    assert warm is not None and type(warm.plugin) is type(classifier.plugin)
    warm.fit(X[: len(X) // 2], y[: len(y) // 2])  # continues on the first fit's scaling
    np.testing.assert_allclose(seen[-1], fitted[: len(X) // 2])
    assert isinstance(new_classifier(factory, 0, SYMBOLS.holding.types).plugin, Spy)


def test_predicates_learned_on_small_scenes_hold_on_large_ones(blocks: Blocks) -> None:
    """The default classifiers, trained on the expert's label of every atom of the states
    of 20 demonstrations (3-4 blocks), agree with the expert on the states of 20
    evaluation tasks' demonstrations (5-6 blocks, 224 states, 5,720 ``On`` atoms).

    Measured (bench/on_generalisation.py --label-all 20): the ensemble with the old
    inputs (plain features, each member 3 negatives per positive) got 142 ``On`` atoms
    wrong, in 81 of the 224 states, all false positives; with the relational columns
    (min-max scaled) and every member on every row, 6 atoms in 6 states. The bars: at
    most 1 in 500 ``On`` atoms wrong (11), in at most 5% of the states (11), and every
    other predicate exact."""
    expert = blocks.expert_interpretation()
    data = AtomDataset()
    for state in demonstrated_states(blocks, "demo", 20, SEED):
        for atom in all_ground_atoms(blocks.predicates, state.objects):
            data.add(state, atom, bool(expert[atom.predicate](state, [atom.objects])[0]))
    factory = classifier_factory(Registry.discover(use_env=False), "ensemble")
    learned = train_classifiers(data, blocks.predicates, factory, SEED)
    wrong = Counter[str]()
    atoms = Counter[str]()
    wrong_states = 0
    evaluation = demonstrated_states(blocks, "test", 20, SEED)
    assert all(len(s.objects_of(BLOCK)) >= 5 for s in evaluation)
    for state in evaluation:
        truth = abstract(state, blocks.predicates, expert)
        guess = abstract(state, blocks.predicates, learned)
        for atom in truth ^ guess:
            wrong[atom.predicate.name] += 1
        for atom in all_ground_atoms(blocks.predicates, state.objects):
            atoms[atom.predicate.name] += 1
        wrong_states += truth != guess
    assert {name: n for name, n in wrong.items() if name != ON.name} == {}
    assert wrong[ON.name] <= atoms[ON.name] / 500
    assert wrong_states <= 0.05 * len(evaluation)
