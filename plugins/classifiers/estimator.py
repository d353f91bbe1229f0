"""What the built-in classifiers share as scikit-learn estimators.

:class:`BinaryClassifier` makes a predicate classifier a scikit-learn classifier: it is a
``ClassifierMixin`` + ``BaseEstimator`` (so ``get_params``, ``set_params``, ``clone``,
``is_classifier``, ``score``, ``cross_val_score`` and ``GridSearchCV`` work), it declares
itself binary-only (a predicate is true or false), and it supplies ``predict``.

apl calls these classifiers with 0/1 labels and finite float rows it has already checked
(:class:`apl.learning.classifier.CheckedClassifier`); a scikit-learn user may pass
anything ``check_estimator`` does: string labels, lists, float32, NaN. So ``fit`` validates
its data in full with scikit-learn's ``validate_data`` (once per retraining: nothing next to
training), and so does ``predict``, which apl never calls. ``predict_proba`` and
``member_proba`` check only that the input is fitted-width rows (:meth:`_rows`): apl calls
them once per state with a handful of rows, and ``validate_data`` costs about four times
the ensemble's prediction itself (6 rows: 650 µs against 150 µs on the shared 2-core
machine).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, ClassifierMixin
from sklearn.exceptions import NotFittedError
from sklearn.utils import Tags
from sklearn.utils.multiclass import check_classification_targets, type_of_target
from sklearn.utils.validation import check_is_fitted, validate_data

from apl.learning.classifier import FloatArray


class BinaryClassifier(ClassifierMixin, BaseEstimator):
    """A binary scikit-learn classifier whose ``predict_proba`` column 1 is P(``classes_[1]``).

    Subclasses implement ``fit`` (starting with :meth:`_fit_data`) and ``predict_proba``;
    with apl's 0/1 labels, ``classes_`` is ``[0, 1]`` and column 1 is P(true).
    """

    classes_: NDArray[Any]
    n_features_in_: int

    def __sklearn_tags__(self) -> Tags:
        tags = super().__sklearn_tags__()
        tags.classifier_tags.multi_class = False
        return tags

    def _fit_data(self, X: ArrayLike, y: ArrayLike) -> tuple[FloatArray, NDArray[np.int64]]:
        """X as float64 rows and y as 0/1 indices into ``classes_``; sets ``classes_`` and
        ``n_features_in_``. A ValueError unless y holds exactly two classes: apl never fits
        on one class (it predicts that class itself), and there is nothing to learn from it.
        """
        X_, y_ = validate_data(self, X, y, dtype=np.float64)
        check_classification_targets(y_)
        kind = type_of_target(y_, input_name="y")
        if kind != "binary":
            raise ValueError(
                f"Only binary classification is supported. The type of the target is {kind}."
            )
        classes, index = np.unique(y_, return_inverse=True)
        if classes.size != 2:
            raise ValueError(
                f"{type(self).__name__} needs examples of 2 classes; got 1 class ({classes[0]!r})"
            )
        self.classes_ = classes
        return X_, index.astype(np.int64)

    def _rows(self, X: ArrayLike) -> FloatArray:
        """``X`` as float64 rows of the fitted width; the error scikit-learn's checks expect."""
        width = getattr(self, "n_features_in_", None)
        if width is None:
            raise NotFittedError(f"This {type(self).__name__} instance is not fitted yet")
        X_ = np.asarray(X, dtype=np.float64)
        if X_.ndim != 2:
            raise ValueError(
                f"{type(self).__name__} takes a 2-D array of shape (n, {width}), got shape "
                f"{X_.shape}: Reshape your data (array.reshape(1, -1) for a single row)"
            )
        if X_.shape[1] != width:
            raise ValueError(
                f"X has {X_.shape[1]} features, but {type(self).__name__} is expecting "
                f"{width} features as input"
            )
        return X_

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Shape (n, 2): P(``classes_[0]``), P(``classes_[1]``)."""
        raise NotImplementedError

    def predict(self, X: ArrayLike) -> NDArray[Any]:
        """The label of each row: ``classes_[1]`` where its probability exceeds 0.5, as apl
        reads an atom as true."""
        check_is_fitted(self)
        X_ = validate_data(self, X, dtype=np.float64, reset=False)
        return self.classes_[(self.predict_proba(X_)[:, 1] > 0.5).astype(np.int64)]
