"""Fitted classifiers as an interpretation, with the probabilities and entropies of atoms.

:class:`LearnedInterpretation` turns fitted classifiers back into an
:data:`~apl.abstraction.Interpretation` (so :func:`~apl.abstraction.abstract` works on it
unchanged) and adds the probabilities and entropies the query policies and explorers need.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from apl.learning.classifier import FloatArray, PredicateClassifier
from apl.learning.features import features
from apl.structs import GroundAtom, Object, Predicate, State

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
        return np.asarray(self.classifier.predict_proba(self.rows(state, groundings)))[:, 1]

    def many(
        self,
        queries: Sequence[tuple[State, Sequence[tuple[Object, ...]]]],
        rows: Sequence[FloatArray] | None = None,
    ) -> list[NDArray[np.bool_]]:
        """``self(state, groundings)`` for each (state, groundings) query, batched: rows of
        all queries go to ``predict_proba`` together, ``MANY_ROWS`` at a time (an ensemble's
        hidden activations for a batch are members x rows x width floats). ``rows``, each
        query's :meth:`rows` (queries without groundings left out), when the caller keeps
        them: they depend on the state only, not on the model."""
        if rows is None:
            rows = [self.rows(s, g) for s, g in queries if g]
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
        return np.asarray(member_proba(self.rows(state, groundings)))

    def rows(self, state: State, groundings: Sequence[tuple[Object, ...]]) -> FloatArray:
        """The classifier's input rows for ``groundings`` in ``state`` (:func:`features`)."""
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
