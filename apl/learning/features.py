"""Classifier inputs: the features of an atom's arguments, their relational columns, scaling.

For the classifier of predicate P, each ground atom P(o1, ..., om) in a state is one row:
the concatenated features of its arguments, X = s[o1] ⊕ ... ⊕ s[om] (the paper's
simplifying assumption that only the arguments matter), then, for each pair of arguments
i < j of the same type, their difference s[oi] - s[oj] (:func:`relational_features`). The
differences are what a relation between two objects of one kind (Blocks' ``On``) depends
on; without them the MLPs learned shortcuts that fail on larger scenes
(docs/architecture.md, "Relational input columns"). A classifier plugin whose
``relational`` attribute is false (the neural ensemble's option ``relational = false``)
is given the concatenated argument features only, as the paper and the authors' code
do (:class:`RelationalScaling`).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from apl.learning.classifier import FloatArray
from apl.structs import Object, State, Type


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
    before it sees them, or, where the plugin's ``relational`` attribute is false, left
    out; everything else is the wrapped plugin's.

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

    @property
    def relational(self) -> bool:
        """Whether the plugin takes the relational columns (unless it says otherwise)."""
        return bool(getattr(self.plugin, "relational", True))

    def fit(self, X: FloatArray, y: NDArray[np.int_]) -> RelationalScaling:
        # a warm-starting plugin continues from its last fit: keep that fit's scaling, so
        # the inputs it continues on mean what they meant (it rescales its own inputs)
        warm = getattr(self.plugin, "warm_start", False) and hasattr(self, "low_")
        if self.relational and not warm:
            self.low_, self.scale_ = column_scaling(X[:, self.start :], 0.0)
        self.plugin.fit(self._inputs(X), y)  # type: ignore[attr-defined]
        return self

    def predict_proba(self, X: FloatArray) -> FloatArray:
        return np.asarray(self.plugin.predict_proba(self._inputs(X)))  # type: ignore[attr-defined]

    def __getattr__(self, name: str) -> object:
        # only reached for what this class lacks: the plugin's member_proba (on scaled
        # rows), warm_start and hyperparameters
        plugin = self.__dict__.get("plugin")
        if plugin is None or name.startswith("__"):  # copying and pickling are this class's
            raise AttributeError(name)
        attr = getattr(plugin, name)
        if name == "member_proba" and callable(attr):
            return lambda X: attr(self._inputs(X))
        return attr

    def _inputs(self, X: FloatArray) -> FloatArray:
        """The plugin's rows: ``X``'s relational columns scaled, or dropped."""
        X = np.array(X, dtype=np.float64)
        if not self.relational:
            return X[:, : self.start]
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
