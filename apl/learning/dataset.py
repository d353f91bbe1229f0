"""Labelled atoms and transitions, their features, and interpretations learned from them.

A labelled atom (state, ground atom, label) is what the expert's answer to a query becomes.
For the classifier of predicate P, each of P's labelled atoms is one row: the concatenated
features of the atom's arguments in the state, X = s[o1] ⊕ ... ⊕ s[om] (the paper's
simplifying assumption that only the arguments matter), then, for each pair of arguments
i < j of the same type, their difference s[oi] - s[oj] (:func:`relational_features`), and
y = the label. The differences are what a relation between two objects of one kind (Blocks'
``On``) depends on; without them the MLPs learned shortcuts that fail on larger scenes
(docs/architecture.md, "Relational input columns").

:class:`LearnedInterpretation` turns fitted classifiers back into an
:data:`~apl.abstraction.Interpretation` (so :func:`~apl.abstraction.abstract` works on it
unchanged) and adds the probabilities and entropies the query policies and explorers need.
"""

from __future__ import annotations

import itertools
import zlib
from collections.abc import Iterable, Iterator, Mapping, Sequence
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
from apl.structs import Action, GroundAtom, Object, Predicate, State, Type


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


def features(
    state: State,
    groundings: Sequence[tuple[Object, ...]],
    types: Sequence[Type] | None = None,
) -> FloatArray:
    """Classifier inputs for ``groundings`` (all of one predicate, whose argument types are
    ``types``; by default the first grounding's objects' types) in ``state``: one row each,
    the arguments' concatenated features and their relational columns
    (:func:`relational_features`)."""
    X = np.stack([state.vec(objs) for objs in groundings])
    return relational_features(X, [o.type for o in groundings[0]] if types is None else types)


def input_width(types: Sequence[Type]) -> int:
    """The width of a classifier input row for arguments of ``types``: their features,
    then one difference per feature for each pair of arguments of one type."""
    pairs = itertools.combinations(types, 2)
    return sum(t.dim for t in types) + sum(a.dim for a, b in pairs if a == b)


def relational_features(X: FloatArray, types: Sequence[Type]) -> FloatArray:
    """``X``'s rows (the concatenated features of arguments of ``types``) with, for each
    pair of arguments i < j of the same type, the features of argument i minus those of
    argument j appended, pairs in order. Rows of a predicate without two arguments of one
    type come back unchanged."""
    starts = np.cumsum([0, *(t.dim for t in types)])
    diffs = [
        X[:, starts[i] : starts[i + 1]] - X[:, starts[j] : starts[j + 1]]
        for i, j in itertools.combinations(range(len(types)), 2)
        if types[i] == types[j]
    ]
    return np.concatenate([X, *diffs], axis=1) if diffs else X


class RelationalScaling:
    """A classifier plugin whose inputs' relational columns (from column ``start`` on; see
    :func:`relational_features`) are min-max normalised to [0, 1] on its training rows
    before it sees them; everything else is the wrapped plugin's.

    The relational columns are differences of features (Blocks: of positions, in metres,
    spanning 0.3-0.6), and what a relation depends on is a small part of that range (a
    block's 4.5 cm footprint). The ensemble leaves columns of range below 1 unstretched
    (``min_scale``), which PickPlace1D's widths need; the relational columns, stretched,
    let its N(0, 1) first layer resolve a block, and no predicate without two arguments of
    one type is affected. Measured in docs/architecture.md ("Relational input columns").
    """

    def __init__(self, plugin: object, start: int) -> None:
        self.plugin = plugin
        self.start = start

    def fit(self, X: FloatArray, y: NDArray[np.int_]) -> RelationalScaling:
        # a warm-starting plugin continues from its last fit: keep that fit's scaling, so
        # the inputs it continues on mean what they meant (it rescales its own inputs)
        if not (getattr(self.plugin, "warm_start", False) and hasattr(self, "low_")):
            self.low_, self.scale_ = column_scaling(X[:, self.start :], 0.0)
        self.plugin.fit(self._scaled(X), y)  # type: ignore[attr-defined]
        return self

    def predict_proba(self, X: FloatArray) -> FloatArray:
        return np.asarray(self.plugin.predict_proba(self._scaled(X)))  # type: ignore[attr-defined]

    def __getattr__(self, name: str) -> object:
        # only reached for what this class lacks: the plugin's member_proba (on scaled
        # rows), warm_start and hyperparameters
        plugin = self.__dict__.get("plugin")
        if plugin is None or name.startswith("__"):  # copying and pickling are this class's
            raise AttributeError(name)
        attr = getattr(plugin, name)
        if name == "member_proba" and callable(attr):
            return lambda X: attr(self._scaled(X))
        return attr

    def _scaled(self, X: FloatArray) -> FloatArray:
        X = np.array(X, dtype=np.float64)
        X[:, self.start :] = (X[:, self.start :] - self.low_) / self.scale_
        return X


def column_scaling(X: FloatArray, min_scale: float = 1.0) -> tuple[FloatArray, FloatArray]:
    """Per-column shift and scale of ``X``: the minimum, and the range raised to at least
    ``min_scale`` (1 for a constant column when ``min_scale`` is 0).

    With ``min_scale`` = 1 (the authors' choice, used by the ensemble and the samplers), a
    column spanning less than 1 (a width, a flag, a grasp offset) is shifted but not
    stretched to [0, 1], so its small variations are not weighed like a pose's.
    """
    low = X.min(axis=0)
    scale = np.maximum(X.max(axis=0) - low, min_scale)
    return low, np.where(scale > 0, scale, 1.0)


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


#: rows per ``predict_proba`` call when classifying many states at once
MANY_ROWS = 4096


class LearnedAtomClassifier:
    """One predicate's fitted classifier as a batched :class:`~apl.abstraction.AtomClassifier`.

    Calling it classifies every grounding of a state with one ``predict_proba`` call: an
    atom is true when the (ensemble-mean) probability exceeds 0.5.
    """

    def __init__(self, predicate: Predicate, classifier: PredicateClassifier) -> None:
        self.predicate = predicate
        self.classifier = classifier

    def __call__(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> NDArray[np.bool_]:
        return self.proba(state, groundings) > 0.5

    def proba(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> FloatArray:
        """P(true) of each grounding, shape (n,)."""
        if not groundings:
            return np.zeros(0)
        return np.asarray(self.classifier.predict_proba(self._features(state, groundings)))[:, 1]

    def many(
        self, queries: Sequence[tuple[State, Sequence[tuple[Object, ...]]]]
    ) -> list[NDArray[np.bool_]]:
        """``self(state, groundings)`` for each (state, groundings) query, batched: rows of
        all queries go to ``predict_proba`` together, ``MANY_ROWS`` at a time (an ensemble's
        hidden activations for a batch are members x rows x width floats)."""
        rows = [features(s, g, self.predicate.types) for s, g in queries if g]
        if not rows:
            return [np.zeros(0, dtype=bool) for _ in queries]
        X = np.concatenate(rows)
        truth = np.concatenate(
            [
                np.asarray(self.classifier.predict_proba(X[i : i + MANY_ROWS]))[:, 1] > 0.5
                for i in range(0, len(X), MANY_ROWS)
            ]
        )
        ends = np.cumsum([len(g) for _, g in queries])
        return np.split(truth, ends[:-1])

    def member_proba(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> FloatArray:
        """Per-member P(true), shape (k, n); a classifier without members counts as k = 1."""
        member_proba = getattr(self.classifier, "member_proba", None)
        if member_proba is None:
            return self.proba(state, groundings)[None, :]
        if not groundings:
            return np.zeros((1, 0))
        return np.asarray(member_proba(self._features(state, groundings)))

    def _features(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> FloatArray:
        return features(state, groundings, self.predicate.types)

    def entropy(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> FloatArray:
        """Entropy of the mean probability, in nats, shape (n,). See :func:`binary_entropy`."""
        return binary_entropy(self.proba(state, groundings))


def binary_entropy(p: FloatArray) -> FloatArray:
    """H(p) = -p ln p - (1 - p) ln(1 - p), in nats (natural log; at most ln 2 ≈ 0.693).

    The authors' code uses bits (at most 1). A threshold α in nats is α / ln 2 in bits, so
    the paper's α = 0.05, applied to nats, is 0.072 bits: H > α holds for p in about
    (0.0087, 0.9913) instead of (0.0056, 0.9944) in bits, so slightly fewer atoms are asked.
    """
    p = np.clip(np.asarray(p, dtype=np.float64), 1e-12, 1 - 1e-12)
    h: FloatArray = -(p * np.log(p) + (1 - p) * np.log1p(-p))
    return h


class LearnedInterpretation(Mapping[Predicate, LearnedAtomClassifier]):
    """Fitted classifiers per predicate, usable wherever an Interpretation is expected.

    Besides the per-predicate classifiers (``interp[P](state, groundings)``, with their own
    ``proba``, ``member_proba`` and ``entropy``), ``proba`` and ``entropy`` here answer for a
    list of ground atoms of any predicates, which is what a query policy holds: each
    predicate is still asked once, batched.
    """

    def __init__(self, classifiers: Mapping[Predicate, PredicateClassifier]) -> None:
        self._by_pred = {p: LearnedAtomClassifier(p, c) for p, c in classifiers.items()}

    def __getitem__(self, predicate: Predicate) -> LearnedAtomClassifier:
        try:
            return self._by_pred[predicate]
        except KeyError:
            raise KeyError(f"no classifier was learned for predicate {predicate.name}") from None

    def __iter__(self) -> Iterator[Predicate]:
        return iter(self._by_pred)

    def __len__(self) -> int:
        return len(self._by_pred)

    def proba(self, state: State, atoms: Sequence[GroundAtom]) -> FloatArray:
        """P(true) of each atom in ``state``, shape (len(atoms),)."""
        out = np.zeros(len(atoms))
        for pred, index, groundings in _group(atoms):
            out[index] = self[pred].proba(state, groundings)
        return out

    def entropy(self, state: State, atoms: Sequence[GroundAtom]) -> FloatArray:
        """Entropy in nats of each atom's mean probability; compare with the query threshold α."""
        return binary_entropy(self.proba(state, atoms))


def _group(
    atoms: Sequence[GroundAtom],
) -> Iterable[tuple[Predicate, list[int], list[tuple[Object, ...]]]]:
    """Atoms grouped by predicate, with their positions, so each predicate is asked once."""
    groups: dict[Predicate, tuple[list[int], list[tuple[Object, ...]]]] = {}
    for i, atom in enumerate(atoms):
        index, groundings = groups.setdefault(atom.predicate, ([], []))
        index.append(i)
        groundings.append(atom.objects)
    return [(p, index, groundings) for p, (index, groundings) in groups.items()]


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
