"""Fitted models reused across retrainings when their training data did not change.

The loop retrains after every episode, but an episode often adds no labelled atom of some
predicate and no transition to some operator's partition. Fitting is deterministic (same
data, same seed, same hyperparameters: same model), so a model whose inputs hash to the
same digest as last time *is* the model a fresh fit would give, and reusing it changes no
result. Only the models of the latest retraining are kept, so memory stays at one model
per predicate and operator.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Iterable, Sequence
from typing import Generic, TypeVar

import numpy as np

from apl.abstraction import Interpretation, groundings, true_atoms
from apl.learning.classifier import FloatArray
from apl.structs import GroundAtom, Predicate, State

M = TypeVar("M")
V = TypeVar("V")

Part = str | int | np.ndarray


def digest(*parts: Part) -> str:
    """A content hash of strings, integers and arrays (dtype and shape included)."""
    h = hashlib.blake2b(digest_size=20)
    for part in parts:
        if isinstance(part, np.ndarray):
            a = np.ascontiguousarray(part)
            h.update(f"array:{a.dtype.str}:{a.shape}:".encode())
            h.update(a.tobytes())
        else:
            h.update(f"{type(part).__name__}:{part}:".encode())
        h.update(b"|")
    return h.hexdigest()


class FitCache(Generic[M]):
    """Models by digest of their inputs; :meth:`rotate` after each retraining drops the
    ones it did not use."""

    def __init__(self) -> None:
        self._kept: dict[str, M] = {}
        self._used: dict[str, M] = {}
        self.hits = 0
        self.misses = 0

    def get(self, key: str, fit: Callable[[], M]) -> M:
        """The model cached under ``key``, or ``fit()``'s, cached."""
        model = self._used.get(key)
        if model is None:
            model = self._kept.get(key)
        if model is None:
            self.misses += 1
            model = fit()
        else:
            self.hits += 1
        self._used[key] = model
        return model

    def rotate(self) -> None:
        """Keep only the models used since the last rotation."""
        self._kept, self._used = self._used, {}


class AbstractionCache:
    """Each state's true atoms per predicate, kept across retrainings while the predicate's
    model is the same object, and the learned classifiers' input rows of each state.

    Operator learning abstracts both states of every transition at each retraining: at
    1,000 PickPlace1D transitions that was 0.3 s of a 0.47-s retraining whose models were
    all reused, and it grows with the data. Yet between two retrainings only the
    predicates whose training data changed get a new model (:class:`FitCache` hands the
    same object back otherwise), and only the last episode's states are new; the rest is
    known. A new model still classifies every state, but from input rows kept since each
    state was first seen (a learned classifier's ``rows``, which depend on the state
    alone). A model is recognised by identity (``classify.classifier`` for a learned
    predicate, else the classifier itself); the cache holds a reference to it and to each
    state, so no id can be reused by another object while it is kept.
    """

    def __init__(self) -> None:
        self._atoms: dict[Predicate, tuple[object, _ByState[list[GroundAtom]]]] = {}
        self._rows: dict[Predicate, _ByState[FloatArray]] = {}

    def abstract_all(
        self,
        states: Sequence[State],
        predicates: Iterable[Predicate],
        interpretation: Interpretation,
    ) -> list[frozenset[GroundAtom]]:
        """:func:`apl.abstraction.abstract_all`, the same sets built in the same order,
        classifying only the states this predicate's current model has not seen."""
        atoms: list[list[GroundAtom]] = [[] for _ in states]
        for pred in predicates:
            classify = interpretation[pred]
            model = getattr(classify, "classifier", classify)
            owner, known = self._atoms.get(pred, (None, {}))
            if owner is not model:
                known = {}
            missing = list({id(s): s for s in states if _get(known, s) is None}.values())
            rows = self._rows_of(missing, pred, classify)
            for state, true in zip(missing, true_atoms(missing, pred, classify, rows), strict=True):
                known[id(state)] = (state, true)
            kept = {id(s): known[id(s)] for s in states}  # states no longer asked about go
            self._atoms[pred] = (model, kept)
            if pred in self._rows:
                inputs = self._rows[pred]
                self._rows[pred] = {i: inputs[i] for i in kept if i in inputs}
            for out, state in zip(atoms, states, strict=True):
                out.extend(kept[id(state)][1])
        return [frozenset(a) for a in atoms]

    def _rows_of(
        self, states: Sequence[State], pred: Predicate, classify: object
    ) -> list[FloatArray] | None:
        """The input rows of ``states`` that have groundings, for a classifier with
        ``rows(state, groundings)``; None for any other."""
        rows_of = getattr(classify, "rows", None)
        if rows_of is None:
            return None
        known = self._rows.setdefault(pred, {})
        out = []
        for state in states:
            combos = groundings(pred, state.objects)
            if not combos:
                continue
            rows = _get(known, state)
            if rows is None:
                rows = rows_of(state, combos)
                known[id(state)] = (state, rows)
            out.append(rows)
        return out


#: values by id of the state they belong to, the state kept beside (see AbstractionCache)
_ByState = dict[int, tuple[State, V]]


def _get(known: _ByState[V], state: State) -> V | None:
    """The value kept for this very state, or None."""
    entry = known.get(id(state))
    return entry[1] if entry is not None and entry[0] is state else None
