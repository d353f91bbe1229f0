"""Interpretations of predicates and the abstraction of states into sets of ground atoms.

An interpretation maps each predicate to a batched classifier: given a state and a list of
object tuples, it answers for all of them at once. Learned classifiers and the expert's
interpretations have the same shape, so ``abstract`` does not care which it is given.
"""

from __future__ import annotations

import functools
import itertools
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from apl.operators import typed_tuples
from apl.structs import GroundAtom, Object, Predicate, State


class AtomClassifier(Protocol):
    """Classifies ground atoms of one predicate in one state, all groundings at once."""

    def __call__(
        self, state: State, groundings: Sequence[tuple[Object, ...]]
    ) -> NDArray[np.bool_]: ...


Interpretation = Mapping[Predicate, AtomClassifier]


def pointwise(holds: Callable[[State, Sequence[Object]], bool]) -> AtomClassifier:
    """Wrap a one-atom test ``holds(state, objects)`` as a batched classifier."""

    def classify(state: State, groundings: Sequence[tuple[Object, ...]]) -> NDArray[np.bool_]:
        return np.array([bool(holds(state, objs)) for objs in groundings], dtype=bool)

    return classify


def groundings(
    predicate: Predicate, objects: Iterable[Object], repeated: bool = False
) -> list[tuple[Object, ...]]:
    """All tuples of distinct objects that fit the predicate's argument types; with
    ``repeated``, every tuple that fits them (``On(b, b)`` too), as ``itertools.product``
    gives them, in the same order as the distinct ones with the repeated ones among them."""
    return list(_groundings(predicate.types, tuple(objects), repeated))


@functools.lru_cache(maxsize=4096)
def _groundings(
    types: tuple[object, ...], objects: tuple[Object, ...], repeated: bool
) -> tuple[tuple[Object, ...], ...]:
    """Memoised: every state of a task has the same objects, and abstraction (thousands of
    times per lookahead and refinement) would otherwise enumerate them every time."""
    if not repeated:
        return tuple(typed_tuples(types, objects))
    ordered = sorted(objects)
    return tuple(itertools.product(*([o for o in ordered if o.type == t] for t in types)))


def all_ground_atoms(
    predicates: Iterable[Predicate], objects: Iterable[Object], repeated: bool = False
) -> list[GroundAtom]:
    """Every ground atom of ``predicates`` over ``objects`` (:func:`groundings`)."""
    objs = sorted(objects)
    return [GroundAtom(p, combo) for p in predicates for combo in groundings(p, objs, repeated)]


def abstract(
    state: State, predicates: Iterable[Predicate], interpretation: Interpretation
) -> frozenset[GroundAtom]:
    """The abstract state: every ground atom whose classifier says true in ``state``."""
    atoms: list[GroundAtom] = []
    objs = state.objects
    for pred in predicates:
        combos = groundings(pred, objs)
        if not combos:
            continue
        truth = interpretation[pred](state, combos)
        atoms.extend(GroundAtom(pred, c) for c, t in zip(combos, truth, strict=True) if t)
    return frozenset(atoms)


def abstract_all(
    states: Sequence[State], predicates: Iterable[Predicate], interpretation: Interpretation
) -> list[frozenset[GroundAtom]]:
    """``abstract`` of each of ``states``. A classifier with a ``many(queries)`` method (the
    learned ones: :meth:`apl.learning.interpretation.LearnedAtomClassifier.many`) answers every
    state's groundings of its predicate in a few batched calls instead of one per state:
    operator learning abstracts every transition at each retraining, thousands of states
    late in a run, where the per-call overhead was most of the cost."""
    atoms: list[list[GroundAtom]] = [[] for _ in states]
    for pred in predicates:
        for out, true in zip(atoms, true_atoms(states, pred, interpretation[pred]), strict=True):
            out.extend(true)
    return [frozenset(a) for a in atoms]


def true_atoms(
    states: Sequence[State],
    predicate: Predicate,
    classify: AtomClassifier,
    rows: Sequence[NDArray[np.float64]] | None = None,
) -> list[list[GroundAtom]]:
    """For each state, its groundings of ``predicate`` that ``classify`` says hold, in the
    order of :func:`groundings` (so that sets built from them iterate alike); batched as
    :func:`abstract_all` says, with ``rows`` passed on to ``many`` where given."""
    queries = [(state, groundings(predicate, state.objects)) for state in states]
    many = getattr(classify, "many", None)
    if many is not None:
        truths = many(queries) if rows is None else many(queries, rows)
    else:
        truths = [classify(s, c) if c else np.zeros(0, dtype=bool) for s, c in queries]
    return [
        [GroundAtom(predicate, c) for c, t in zip(combos, truth, strict=True) if t]
        for (_, combos), truth in zip(queries, truths, strict=True)
    ]


def goal_holds(state: State, goal: Iterable[GroundAtom], interpretation: Interpretation) -> bool:
    """True when every goal atom holds under ``interpretation``."""
    by_pred: dict[Predicate, list[tuple[Object, ...]]] = {}
    for atom in goal:
        by_pred.setdefault(atom.predicate, []).append(atom.objects)
    return all(bool(np.all(interpretation[p](state, c))) for p, c in by_pred.items())
