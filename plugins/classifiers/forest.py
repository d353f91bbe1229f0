"""A random forest predicate classifier: scikit-learn's, with its trees as ensemble members.

The trees of a forest disagree where the data leave room, much as the MLP ensemble's
members do, so ``member_proba`` exposes them and the forest can stand in for the ensemble
in uncertainty-driven querying and exploration.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from sklearn.ensemble import RandomForestClassifier

from apl.learning.classifier import FloatArray
from apl.plugins.classifiers.estimator import BinaryClassifier


class RandomForest(BinaryClassifier):
    """``sklearn.ensemble.RandomForestClassifier`` behind apl's classifier contract, itself a
    scikit-learn classifier that adds ``member_proba`` (its trees)."""

    def __init__(
        self,
        n_estimators: int = 100,
        max_depth: int | None = None,
        min_samples_leaf: int = 1,
        random_state: int | None = 0,
    ) -> None:
        self.n_estimators = n_estimators
        self.max_depth = max_depth
        self.min_samples_leaf = min_samples_leaf
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike) -> RandomForest:
        """Fit the forest on the labels as 0/1 indices into ``classes_``, so that column 1
        of its per-class probabilities is always P(``classes_[1]``)."""
        X_, index = self._fit_data(X, y)
        self.forest_ = RandomForestClassifier(
            n_estimators=self.n_estimators,
            max_depth=self.max_depth,
            min_samples_leaf=self.min_samples_leaf,
            random_state=self.random_state,
            n_jobs=1,
        ).fit(X_, index)
        return self

    def member_proba(self, X: ArrayLike) -> FloatArray:
        """Each tree's P(``classes_[1]``); their mean is the forest's ``predict_proba``."""
        X_ = self._rows(X)
        return np.stack([t.predict_proba(X_)[:, 1] for t in self.forest_.estimators_])

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Shape (n, 2): 1 - p and p, p being the forest's P(``classes_[1]``)."""
        X_ = self._rows(X)  # first: an unfitted forest is a NotFittedError
        p = self.forest_.predict_proba(X_)[:, 1]
        return np.stack([1.0 - p, p], axis=1)
