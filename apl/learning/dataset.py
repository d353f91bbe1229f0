"""Labelled atoms and transitions, and the classifiers trained on them.

A labelled atom (state, ground atom, label) is what the expert's answer to a query becomes;
each is one row of its predicate's training set (:mod:`apl.learning.features` says which
columns), and :func:`train_classifiers` fits one classifier per predicate on them, giving
a :class:`~apl.learning.interpretation.LearnedInterpretation`.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from apl.learning.cache import FitCache, digest
from apl.learning.classifier import (
    CheckedClassifier,
    ClassifierFactory,
    FloatArray,
    PredicateClassifier,
)
from apl.learning.features import RelationalScaling, input_width, relational_features
from apl.learning.interpretation import LearnedAtomClassifier, LearnedInterpretation
from apl.structs import Action, GroundAtom, Predicate, State, Type


@dataclass(frozen=True)
class LabelledAtom:
    """The expert's answer about one ground atom in one state."""

    state: State = field(compare=False)
    atom: GroundAtom
    label: bool


@dataclass(frozen=True)
class Transition:
    """One step of experience: f(state, action) = next_state."""

    state: State
    action: Action
    next_state: State


@dataclass
class AtomDataset:
    """The growing set of labelled atoms, kept in the order they arrived."""

    examples: list[LabelledAtom] = field(default_factory=list)

    def add(self, state: State, atom: GroundAtom, label: bool) -> None:
        self.examples.append(LabelledAtom(state, atom, bool(label)))

    def __len__(self) -> int:
        return len(self.examples)

    def __iter__(self) -> Iterator[LabelledAtom]:
        return iter(self.examples)

    def predicates(self) -> list[Predicate]:
        """The predicates with at least one example, in order of first appearance."""
        return list(dict.fromkeys(ex.atom.predicate for ex in self.examples))

    def xy(self, predicate: Predicate) -> tuple[FloatArray, NDArray[np.int_]]:
        """The training set of ``predicate``'s classifier: X (n, d) and y (n,) in {0, 1}, with
        d = :func:`input_width` of its argument types."""
        rows = [ex for ex in self.examples if ex.atom.predicate == predicate]
        if not rows:
            raise ValueError(f"the dataset has no labelled atoms of {predicate.name}")
        X = relational_features(
            np.stack([ex.state.vec(ex.atom.objects) for ex in rows]), predicate.types
        )
        y = np.array([ex.label for ex in rows], dtype=np.int64)
        return X, y


def derived_seed(seed: int, name: str) -> int:
    """A seed for the model called ``name`` (a predicate, an operator) within a run's seed:
    stable across runs and processes, and independent of which other models exist."""
    entropy = [seed, zlib.crc32(name.encode())]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def new_classifier(
    factory: ClassifierFactory, seed: int, types: Sequence[Type]
) -> CheckedClassifier:
    """A fresh classifier for a predicate of argument ``types``: the factory's, its
    relational columns, if any, min-max scaled (:class:`RelationalScaling`)."""
    classifier = factory(seed)
    start = sum(t.dim for t in types)
    if input_width(types) > start:
        classifier.plugin = RelationalScaling(classifier.plugin, start)
    return classifier


def train_classifiers(
    dataset: AtomDataset,
    predicates: Iterable[Predicate],
    factory: ClassifierFactory,
    seed: int,
    cache: FitCache[PredicateClassifier] | None = None,
    previous: LearnedInterpretation | None = None,
) -> LearnedInterpretation:
    """Fit one fresh classifier per predicate on its labelled atoms (the paper retrains from
    scratch after each episode). Every predicate needs at least one labelled atom.

    With ``cache`` (one per factory), a predicate whose training set and seed are those of a
    cached fit gets that fitted classifier back instead of an identical new one. With
    ``previous``, the last retraining's interpretation, a plugin that warm-starts continues
    from a copy of its previous classifier instead of a fresh one.
    """
    fitted: dict[Predicate, PredicateClassifier] = {}
    for pred in predicates:
        X, y = dataset.xy(pred)
        pred_seed = derived_seed(seed, pred.name)
        last = previous.get(pred) if previous is not None else None

        def fit(
            X: FloatArray = X,
            y: NDArray[np.int_] = y,
            s: int = pred_seed,
            last: LearnedAtomClassifier | None = last,
            types: tuple[Type, ...] = pred.types,
        ) -> PredicateClassifier:
            warm = (
                last.classifier.warm_copy()
                if last is not None and isinstance(last.classifier, CheckedClassifier)
                else None
            )
            return (warm if warm is not None else new_classifier(factory, s, types)).fit(X, y)

        if cache is None:
            fitted[pred] = fit()
        else:
            fitted[pred] = cache.get(digest(pred.name, pred_seed, X, y), fit)
    return LearnedInterpretation(fitted)
