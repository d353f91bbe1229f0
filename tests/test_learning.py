"""Learning from data on PickPlace1D: datasets, learned interpretations, operators, samplers."""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np
import pytest
import torch

from apl.abstraction import (
    Interpretation,
    abstract,
    abstract_all,
    all_ground_atoms,
    groundings,
)
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import BLOCKS, COVERS, HAND_EMPTY, HOLDING, ROBOT_OBJ, TARGETS
from apl.evaluation import evaluate
from apl.learner import demonstrations
from apl.learning.cache import AbstractionCache, FitCache
from apl.learning.classifier import PredicateClassifier, classifier_factory
from apl.learning.dataset import AtomDataset, Transition, train_classifiers
from apl.learning.features import features
from apl.learning.interpretation import LearnedInterpretation, binary_entropy
from apl.learning.operator_learning import Segment, equal_up_to_renaming, learn_operators
from apl.learning.sampler_learning import (
    GaussianSampler,
    SamplerMemory,
    fit_sampler,
    learn_samplers,
)
from apl.operators import Operator
from apl.planning.bilevel import BilevelPlanner
from apl.registry import Registry
from apl.structs import GroundAtom, State

SEED = 0


def _random_transitions(
    domain: PickPlace1D, split: str, n_tasks: int, steps: int, seed: int
) -> list[Transition]:
    """Uniformly random actions, ``steps`` of them from each task's initial state."""
    rng = np.random.default_rng(seed)
    (ctrl,) = domain.controllers
    out = []
    for task in domain.sample_tasks(split, n_tasks, seed):
        state = task.init
        for _ in range(steps):
            action = ctrl.action((), rng.uniform(ctrl.low, ctrl.high))
            nxt = domain.simulate(state, action)
            out.append(Transition(state, action, nxt))
            state = nxt
    return out


def _label_everything(domain: PickPlace1D, states: list[State]) -> AtomDataset:
    """The expert's label of every ground atom in every state (the test plays the expert)."""
    expert = domain.expert_interpretation()
    data = AtomDataset()
    for state in states:
        for atom in all_ground_atoms(domain.predicates, state.objects):
            data.add(state, atom, bool(expert[atom.predicate](state, [atom.objects])[0]))
    return data


@pytest.fixture(scope="module")
def ensemble(domain: PickPlace1D, demos: list[Transition]) -> LearnedInterpretation:
    states = {id(s): s for t in demos for s in (t.state, t.next_state)}  # each state once
    data = _label_everything(domain, list(states.values()))
    factory = classifier_factory(Registry.discover(use_env=False), "ensemble")
    return train_classifiers(data, domain.predicates, factory, SEED)


# -- datasets and learned interpretations ----------------------------------------------


def test_dataset_rows_concatenate_argument_features(domain: PickPlace1D) -> None:
    state = domain.sample_tasks("demo", 1, SEED)[0].init
    data = AtomDataset()
    data.add(state, COVERS(BLOCKS[1], TARGETS[0]), True)
    data.add(state, HOLDING(ROBOT_OBJ, BLOCKS[0]), False)
    data.add(state, COVERS(BLOCKS[0], TARGETS[1]), False)
    X, y = data.xy(COVERS)
    np.testing.assert_array_equal(X[0], np.concatenate([state[BLOCKS[1]], state[TARGETS[0]]]))
    assert X.shape == (2, 5) and y.tolist() == [1, 0]
    assert data.predicates() == [COVERS, HOLDING]
    with pytest.raises(ValueError, match="no labelled atoms of HandEmpty"):
        data.xy(HAND_EMPTY)
    assert features(state, [(ROBOT_OBJ,)]).shape == (1, 3)


def test_binary_entropy_is_in_nats() -> None:
    h = binary_entropy(np.array([0.5, 0.0, 1.0]))
    np.testing.assert_allclose(h, [np.log(2), 0, 0], atol=1e-9)
    assert binary_entropy(np.array([0.0087]))[0] == pytest.approx(0.05, abs=5e-4)


def test_learned_interpretation_answers_in_batches(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    states = [t.next_state for t in demos[:30]]
    data = _label_everything(domain, states)
    factory = classifier_factory(Registry.discover(use_env=False), "forest")
    interp = train_classifiers(data, domain.predicates, factory, SEED)
    assert set(interp) == set(domain.predicates) and len(interp) == 3
    state = states[0]
    atoms = all_ground_atoms(domain.predicates, state.objects)
    p = interp.proba(state, atoms)
    assert p.shape == (len(atoms),) and ((p >= 0) & (p <= 1)).all()
    np.testing.assert_allclose(interp.entropy(state, atoms), binary_entropy(p))
    true_atoms = {a for a, q in zip(atoms, p, strict=True) if q > 0.5}
    assert abstract(state, domain.predicates, interp) == true_atoms
    combos = groundings(COVERS, state.objects)
    assert interp[COVERS].member_proba(state, combos).shape == (100, len(combos))
    # the same data and seed give the same classifiers
    again = train_classifiers(data, domain.predicates, factory, SEED)
    np.testing.assert_array_equal(again.proba(state, atoms), p)


def test_abstracting_many_states_at_once_equals_one_by_one(
    domain: PickPlace1D, demos: list[Transition], ensemble: LearnedInterpretation
) -> None:
    """Operator learning abstracts every transition in batched calls; the answer must be
    each state's own abstraction, for learned and for expert interpretations."""
    states = [s for t in demos for s in (t.state, t.next_state)]
    for interp in (ensemble, domain.expert_interpretation()):
        batched = abstract_all(states, domain.predicates, interp)
        assert batched == [abstract(s, domain.predicates, interp) for s in states]
    assert any(COVERS in {a.predicate for a in atoms} for atoms in batched)


class _Counting:
    """A fitted classifier that counts the rows it is asked about."""

    def __init__(self, inner: PredicateClassifier) -> None:
        self.inner = inner
        self.rows = 0

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        self.rows += len(X)
        return np.asarray(self.inner.predict_proba(X))


def test_abstractions_kept_across_retrainings_are_the_same_and_cost_only_new_states(
    domain: PickPlace1D, demos: list[Transition], ensemble: LearnedInterpretation
) -> None:
    """The learner's AbstractionCache answers exactly what abstract_all does (the same sets,
    iterating in the same order, so operator learning cannot tell), while an unchanged
    model is asked only about states it has not seen, and a new model about every state."""
    states = [s for t in demos for s in (t.state, t.next_state)]
    half = len(states) // 2
    counting = {p: _Counting(ensemble[p].classifier) for p in domain.predicates}
    interp = LearnedInterpretation(counting)  # type: ignore[arg-type]
    cache = AbstractionCache()
    for part in (states[:half], states):
        kept = cache.abstract_all(part, domain.predicates, interp)
        plain = abstract_all(part, domain.predicates, ensemble)
        assert kept == plain and [list(a) for a in kept] == [list(a) for a in plain]
    distinct = list({id(s): s for s in states}.values())  # a next state starts the next step
    per_state = [len(groundings(COVERS, s.objects)) for s in distinct]
    assert counting[COVERS].rows == sum(per_state)  # the first half's rows were asked once
    renewed = LearnedInterpretation({**counting, COVERS: _Counting(ensemble[COVERS].classifier)})  # type: ignore[dict-item]
    assert cache.abstract_all(states, domain.predicates, renewed) == abstract_all(
        states, domain.predicates, ensemble
    )
    assert renewed[COVERS].classifier.rows == sum(per_state)  # type: ignore[attr-defined]
    assert counting[HOLDING].rows == sum(len(groundings(HOLDING, s.objects)) for s in distinct)
    with_cache = learn_operators(demos, domain.predicates, interp, abstractions=cache)
    assert [p.operator for p in with_cache] == [
        p.operator for p in learn_operators(demos, domain.predicates, ensemble)
    ]


def test_ensemble_agrees_with_expert_on_random_states(
    domain: PickPlace1D, ensemble: LearnedInterpretation
) -> None:
    """The issue's bar: >= 95% of the ground atoms of 1,000 states reached by random actions
    from evaluation tasks' initial states (3 random steps from each of 1,000 test tasks)."""
    expert = domain.expert_interpretation()
    walks = _random_transitions(domain, "test", 1000, domain.horizon, seed=SEED + 1)
    states = [t.next_state for t in walks[domain.horizon - 1 :: domain.horizon]]
    assert len(states) == 1000
    agree = total = 0
    for state in states:
        atoms = all_ground_atoms(domain.predicates, state.objects)
        truth = np.array([expert[a.predicate](state, [a.objects])[0] for a in atoms])
        agree += int(((ensemble.proba(state, atoms) > 0.5) == truth).sum())
        total += len(atoms)
    print(f"\nensemble agrees with the expert on {agree}/{total} = {agree / total:.4f} atoms")
    assert agree / total >= 0.95


def test_learned_predicates_recover_the_reference_operators(
    domain: PickPlace1D, demos: list[Transition], ensemble: LearnedInterpretation
) -> None:
    partitions = learn_operators(demos, domain.predicates, ensemble)
    assert equal_up_to_renaming([p.operator for p in partitions], domain.reference_operators())


def test_learned_predicates_operators_and_samplers_solve_45_of_50(
    domain: PickPlace1D, demos: list[Transition], ensemble: LearnedInterpretation
) -> None:
    """The issue's bar for learning from labelled data: everything learned, then planned."""
    operators = learn_samplers(learn_operators(demos, domain.predicates, ensemble), SEED)
    planner = BilevelPlanner(
        domain_name=domain.name, types=domain.types, predicates=domain.predicates,
        operators=operators, interpretation=ensemble, simulate=domain.simulate,
        planner=Registry.discover(use_env=False).create("planners", "pyperplan"),
    )  # fmt: skip
    summary = evaluate(
        planner, domain.sample_tasks("test", 50, SEED), simulate=domain.simulate,
        expert=domain.expert_interpretation(), seed=SEED, max_steps=domain.max_eval_steps,
    )  # fmt: skip
    print(f"\nlearned models solve {summary.solved}/50")
    assert summary.solved >= 45


# -- operator learning -------------------------------------------------------------------


def _learn(
    domain: PickPlace1D, transitions: list[Transition], interp: Interpretation, min_data: int = 10
) -> list[Operator]:
    return [p.operator for p in learn_operators(transitions, domain.predicates, interp, min_data)]


def test_expert_predicates_give_the_reference_operators(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    data = demos + _random_transitions(domain, "explore", 200, domain.horizon, seed=SEED)
    learned = _learn(domain, data, domain.expert_interpretation())
    assert equal_up_to_renaming(learned, domain.reference_operators())
    assert [op.name for op in learned] == ["PickPlace0", "PickPlace1"]
    assert _learn(domain, data, domain.expert_interpretation()) == learned  # deterministic


def test_operators_keep_their_data_for_sampler_learning(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    expert = domain.expert_interpretation()

    def atoms(state: State) -> frozenset[GroundAtom]:
        return abstract(state, domain.predicates, expert)

    partitions = learn_operators(demos, domain.predicates, expert)
    changed = [t for t in demos if atoms(t.state) != atoms(t.next_state)]
    assert sum(len(p.segments) for p in partitions) == len(changed)
    for part in partitions:
        for seg in part.segments:
            ground = part.operator.ground(seg.objects)
            before = atoms(seg.transition.state)
            assert ground.applicable(before)
            assert ground.apply(before) == atoms(seg.transition.next_state)


def test_min_data_drops_rare_partitions(domain: PickPlace1D, demos: list[Transition]) -> None:
    """Long random walks put a block down off target now and then: a real but rare effect."""
    data = demos + _random_transitions(domain, "explore", 100, 20, seed=SEED)
    every = learn_operators(data, domain.predicates, domain.expert_interpretation(), min_data=1)
    kept = _learn(domain, data, domain.expert_interpretation())
    assert any(len(p.segments) < 10 for p in every)
    assert equal_up_to_renaming(kept, [p.operator for p in every if len(p.segments) >= 10])
    assert _learn(domain, demos[:5], domain.expert_interpretation()) == []


def test_min_share_drops_partitions_below_a_share_of_the_changing_transitions(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """The share is of the transitions that changed the abstract state (those operators
    are learned from), and it applies on top of min_data, never below it."""
    expert = domain.expert_interpretation()
    data = demos + _random_transitions(domain, "explore", 100, 20, seed=SEED)
    every = learn_operators(data, domain.predicates, expert, min_data=1)
    sizes = sorted(len(p.segments) for p in every)
    changed = sum(sizes)
    assert len(set(sizes)) >= 3
    for cut in sorted(set(sizes))[1:3]:  # a share between two partition sizes
        share = (cut - 0.5) / changed
        kept = learn_operators(data, domain.predicates, expert, min_data=1, min_share=share)
        assert equal_up_to_renaming(
            [p.operator for p in kept], [p.operator for p in every if len(p.segments) >= cut]
        )
    tiny = 0.5 / changed  # below every partition: min_data alone decides
    floor = learn_operators(data, domain.predicates, expert, min_data=10, min_share=tiny)
    assert [p.operator for p in floor] == _learn(domain, data, expert)


def test_equal_up_to_renaming_notices_real_differences(domain: PickPlace1D) -> None:
    pick, place = domain.reference_operators()
    assert equal_up_to_renaming([place, pick], [pick, place])
    renamed = Operator(
        "Grab",
        tuple(reversed(pick.parameters)),
        pick.preconditions,
        pick.add_effects,
        pick.delete_effects,
        pick.controller,
        (),
    )
    assert equal_up_to_renaming([renamed, place], [pick, place])
    no_pre = Operator(
        "Pick",
        pick.parameters,
        frozenset(),
        pick.add_effects,
        pick.delete_effects,
        pick.controller,
        (),
    )
    assert not equal_up_to_renaming([no_pre, place], [pick, place])
    assert not equal_up_to_renaming([pick], [pick, place])
    assert not equal_up_to_renaming([pick, pick], [pick, place])


# -- sampler learning --------------------------------------------------------------------


def test_samplers_fit_their_data_and_round_trip(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    partitions = learn_operators(demos, domain.predicates, domain.expert_interpretation())
    operators = learn_samplers(partitions, seed=SEED)
    rng = np.random.default_rng(0)
    for op, part in zip(operators, partitions, strict=True):
        assert isinstance(op.sampler, GaussianSampler)
        errors = []
        for seg in part.segments:
            mean, std = op.sampler.distribution(seg.transition.state, seg.objects)
            errors.append(abs(mean[0] - seg.transition.action.params[0]))
            assert std[0] > 0
            x = op.sampler(seg.transition.state, seg.objects, rng)
            assert x.shape == (1,) and 0.0 <= x[0] <= 1.0
        assert np.median(errors) < 0.02, op.name
        buffer = io.BytesIO()
        torch.save(op.sampler.state_dict(), buffer)
        buffer.seek(0)
        loaded = GaussianSampler.from_state_dict(
            torch.load(buffer, weights_only=True), op.controller
        )
        seg = part.segments[0]
        np.testing.assert_array_equal(
            loaded.distribution(seg.transition.state, seg.objects),
            op.sampler.distribution(seg.transition.state, seg.objects),
        )
    again = learn_samplers(partitions, seed=SEED)
    seg = partitions[0].segments[0]
    first = operators[0].sampler
    assert first is not None and again[0].sampler is not None
    np.testing.assert_array_equal(
        again[0].sampler(seg.transition.state, seg.objects, np.random.default_rng(1)),
        first(seg.transition.state, seg.objects, np.random.default_rng(1)),
    )


def test_unchanged_data_reuses_the_last_fits(domain: PickPlace1D, demos: list[Transition]) -> None:
    """The learner's caches: a model whose data did not change is the one a refit gives."""
    states = [t.next_state for t in demos[:10]]
    data = _label_everything(domain, states)
    factory = classifier_factory(Registry.discover(use_env=False), "forest")
    cache: FitCache[PredicateClassifier] = FitCache()
    first = train_classifiers(data, domain.predicates, factory, SEED, cache)
    cache.rotate()
    data.add(states[0], COVERS(BLOCKS[0], TARGETS[0]), True)  # new data for Covers only
    second = train_classifiers(data, domain.predicates, factory, SEED, cache)
    assert (cache.hits, cache.misses) == (2, 4)
    for pred in domain.predicates:
        same = first[pred].classifier is second[pred].classifier
        assert same == (pred != COVERS)
    partitions = learn_operators(demos, domain.predicates, domain.expert_interpretation())
    samplers = SamplerMemory()
    cached = learn_samplers(partitions, SEED, 50, samplers)
    samplers.rotate()
    again = learn_samplers(partitions, SEED, 50, samplers)
    assert samplers.hits == len([op for op in again if op.sampler is not None])
    assert all(a.sampler is b.sampler for a, b in zip(cached, again, strict=True))
    fresh = learn_samplers(partitions, SEED, 50)
    seg = partitions[0].segments[0]
    fresh_sampler, cached_sampler = fresh[0].sampler, cached[0].sampler
    assert isinstance(fresh_sampler, GaussianSampler)
    assert isinstance(cached_sampler, GaussianSampler)
    np.testing.assert_array_equal(
        fresh_sampler.distribution(seg.transition.state, seg.objects),
        cached_sampler.distribution(seg.transition.state, seg.objects),
    )


def test_expert_predicates_give_the_blocks_reference_operators() -> None:
    """Blocks' demonstrations, abstracted by the expert, cluster into exactly the four
    hand-written operators (Pick from the table, Pick off a block, Stack, PutOnTable)."""
    from apl.domains.blocks import Blocks

    blocks = Blocks()
    transitions = demonstrations(blocks, 30, SEED)
    parts = learn_operators(transitions, blocks.predicates, blocks.expert_interpretation(), 1)
    assert equal_up_to_renaming([p.operator for p in parts], blocks.reference_operators())
    blocks.close()


def _sampler_nll(sampler: GaussianSampler, segments: Sequence[Segment]) -> float:
    """Mean Gaussian negative log-likelihood of the segments' parameters, controller units."""
    total = 0.0
    for seg in segments:
        mean, std = sampler.distribution(seg.transition.state, seg.objects)
        z = (np.asarray(seg.transition.action.params) - mean) / std
        total += float(np.sum(0.5 * z**2 + np.log(std)))
    return total / len(segments)


def test_sampler_restarts_keep_the_best_fit_and_reach_the_effects(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """The best of several initialisations fits at least as well as the first alone, and
    its actions achieve the operator's effects."""
    interpretation = domain.expert_interpretation()
    partitions = learn_operators(demos, domain.predicates, interpretation)
    place = next(p for p in partitions if COVERS in {a.predicate for a in p.operator.add_effects})
    op = place.operator
    X = np.stack([s.transition.state.vec(s.objects) for s in place.segments])
    Y = np.array([s.transition.action.params for s in place.segments])
    rng = np.random.default_rng(0)
    for seed in range(3):
        one = fit_sampler(X, Y, op.controller, seed, n_iter=1000, restarts=1)
        best = fit_sampler(X, Y, op.controller, seed, n_iter=1000, restarts=8)
        assert _sampler_nll(best, place.segments) <= _sampler_nll(one, place.segments) + 1e-6
        reached = 0
        for seg in place.segments:
            ground = op.with_sampler(best).ground(seg.objects)
            state = seg.transition.state
            action = ground.sample_action(state, rng)
            after = abstract(domain.simulate(state, action), domain.predicates, interpretation)
            reached += ground.add_effects <= after
        assert reached / len(place.segments) >= 0.7, (seed, reached, len(place.segments))
