"""The expert's own interpretation behind the classifier contract: a diagnostic, not a learner.

``--classifier expert:DOMAIN`` puts the registered domain DOMAIN's scripted
interpretation where the learned classifiers would be, so that a run (``no-explore``
above all) measures operator and sampler learning and bilevel planning alone, with perfect
predicates: if it fails, the fault is not in the classifiers.

A classifier plugin is built per predicate but is told only a seed, so this one recognises
its predicate by that seed: apl seeds predicate P's classifier with
:func:`apl.learning.dataset.derived_seed` of (run seed, P's name), and the plugin looks for
the domain predicate whose derived seed, for some run seed below ``MAX_RUN_SEED``, is the
one it was given. ``fit`` ignores its labels (the expert needs none) beyond checking that
the input width is that predicate's.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from apl.abstraction import Interpretation
from apl.learning.classifier import FloatArray
from apl.learning.dataset import derived_seed
from apl.learning.features import input_width
from apl.registry import PluginError, Registry
from apl.structs import Object, Predicate, State

#: run seeds searched when recognising a predicate by its classifier's seed
MAX_RUN_SEED = 10_000


@functools.lru_cache(maxsize=8)
def _expert(domain: str) -> tuple[tuple[Predicate, ...], Interpretation]:
    """The domain's predicates and expert interpretation; one domain instance per process
    (a PyBullet domain holds a physics client, which five classifiers need not each open)."""
    instance = Registry.discover().create("domains", domain)
    return tuple(instance.predicates), instance.expert_interpretation()


@functools.lru_cache(maxsize=64)
def _seed_table(names: tuple[str, ...]) -> dict[int, str]:
    """Derived classifier seed -> predicate name, over every run seed below MAX_RUN_SEED."""
    return {derived_seed(run, name): name for name in names for run in range(MAX_RUN_SEED)}


class ExpertClassifier:
    """Predicts the expert's truth value of its predicate from the arguments' features."""

    def __init__(self, domain: str, seed: int = 0) -> None:
        self.domain = domain
        self.seed = seed

    def _predicate(self) -> Predicate:
        predicates, _ = _expert(self.domain)
        name = _seed_table(tuple(p.name for p in predicates)).get(self.seed)
        if name is None:
            raise PluginError(
                f"classifier plugin 'expert': seed {self.seed} is not the seed apl derives for "
                f"any predicate of {self.domain!r} from a run seed below {MAX_RUN_SEED}"
            )
        return next(p for p in predicates if p.name == name)

    def fit(self, X: FloatArray, y: NDArray[np.int_]) -> ExpertClassifier:
        predicate = self._predicate()
        width = input_width(predicate.types)
        if np.asarray(X).shape[1] != width:
            raise ValueError(
                f"{predicate.name} takes {width} features, the training input has "
                f"{np.asarray(X).shape[1]}"
            )
        self.predicate_ = predicate
        self.width_ = width
        return self

    def predict_proba(self, X: FloatArray) -> FloatArray:
        """Each row's arguments become objects of one state; the expert classifies them all.
        Only a row's first columns, the arguments' own features, are read: the relational
        ones after them (:func:`~apl.learning.features.relational_features`) follow from them."""
        X = np.asarray(X, dtype=np.float64)
        if X.ndim != 2 or X.shape[1] != self.width_:
            raise ValueError(f"expected rows of {self.width_} features, got shape {X.shape}")
        types = self.predicate_.types
        data: dict[Object, FloatArray] = {}
        rows: list[tuple[Object, ...]] = []
        for i, row in enumerate(X):
            objs, start = [], 0
            for j, type_ in enumerate(types):
                obj = Object(f"r{i}_{j}", type_)
                data[obj] = row[start : start + type_.dim]
                start += type_.dim
                objs.append(obj)
            rows.append(tuple(objs))
        _, interpretation = _expert(self.domain)
        truth = np.asarray(interpretation[self.predicate_](State(data), rows), dtype=np.float64)
        return np.stack([1.0 - truth, truth], axis=1)
