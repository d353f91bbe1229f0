"""The predicate-classifier contract, shaped exactly like scikit-learn's, and its guard.

A predicate classifier is built with its hyperparameters and a seed (``random_state``,
scikit-learn's name, when its constructor takes it; see :func:`seed_keyword`), learns with
``fit(X, y)`` (returning ``self``) and answers with ``predict_proba(X)`` of shape (n, 2),
column 1 being P(true). Ensembles also give ``member_proba(X)``, shape (k, n), the
per-member P(true). Because this is scikit-learn's shape, every scikit-learn classifier is
already a plugin: ``sklearn:sklearn.svm.SVC``, or any importable estimator class as
``sklearn:package.module:Class``, builds one through :func:`sklearn_classifier`.

apl never calls a plugin directly. :class:`CheckedClassifier` stands between them and does
what every plugin would otherwise repeat or get subtly wrong: it refuses a plugin that
lacks a method or answers with the wrong shape or NaN (a :class:`PluginError` naming the
plugin), checks the input width, and handles a training set with one class only by
predicting that class without training (as the authors' code does), since many
classifiers (SVC, logistic regression) refuse such data and ensembles learn nothing from it.
"""

from __future__ import annotations

import copy
import difflib
import importlib
import inspect
from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from apl.registry import PluginError, Registry
from apl.timelimit import TimeLimitExceeded, time_limit

FloatArray = NDArray[np.float64]


@runtime_checkable
class PredicateClassifier(Protocol):
    """A binary classifier over fixed-width feature vectors, scikit-learn style."""

    def fit(self, X: FloatArray, y: NDArray[np.int_]) -> PredicateClassifier:
        """Learn from X (n, d) and labels y (n,) in {0, 1}; return ``self``."""
        ...

    def predict_proba(self, X: FloatArray) -> FloatArray:
        """Shape (n, 2): column 0 is P(false), column 1 is P(true)."""
        ...


@runtime_checkable
class EnsembleClassifier(PredicateClassifier, Protocol):
    """A classifier made of members whose disagreement measures epistemic uncertainty."""

    def member_proba(self, X: FloatArray) -> FloatArray:
        """Shape (k, n): P(true) according to each of the k members."""
        ...


#: builds one fresh, unfitted classifier from a seed; one call per predicate
ClassifierFactory = Callable[[int], "CheckedClassifier"]


class CheckedClassifier:
    """A plugin classifier behind apl's checks; itself a :class:`PredicateClassifier`.

    ``name`` is what errors call the plugin (its registry name). A plugin without
    ``member_proba`` counts as a one-member ensemble, so callers that want per-member
    probabilities (for BALD-style scores) need no special case. Whatever the plugin
    raises becomes a :class:`PluginError` naming it, and a ``fit`` still running after
    ``fit_timeout`` seconds is interrupted (see :mod:`apl.timelimit`).
    """

    def __init__(self, plugin: Any, name: str, fit_timeout: float | None = None) -> None:
        for method in ("fit", "predict_proba"):
            if not callable(getattr(plugin, method, None)):
                raise PluginError(
                    f"classifier plugin {name!r} ({type(plugin).__name__}) has no {method}() "
                    "method; a classifier needs fit(X, y) and predict_proba(X)"
                )
        self.plugin = plugin
        self.name = name
        self.fit_timeout = fit_timeout
        self.n_features_: int | None = None
        self.constant_: int | None = None

    def fit(self, X: ArrayLike, y: ArrayLike) -> CheckedClassifier:
        X_ = np.asarray(X, dtype=np.float64)
        labels = np.asarray(y).reshape(-1)
        if X_.ndim != 2 or X_.shape[0] != labels.shape[0] or X_.shape[0] == 0:
            raise ValueError(
                f"classifier {self.name!r}: fit needs X of shape (n, d) and y of shape (n,) "
                f"with n > 0, got X {X_.shape} and y {labels.shape}"
            )
        if not np.isin(labels, (0, 1)).all():
            raise ValueError(f"classifier {self.name!r}: labels must be 0/1 or booleans")
        if not np.isfinite(X_).all():  # the data's fault, not the plugin's: say so
            raise ValueError(
                f"classifier {self.name!r}: training inputs contain NaN or inf (the "
                "domain's states do), so no classifier can be learned from them"
            )
        y_ = labels.astype(np.int64)
        self.n_features_ = X_.shape[1]
        classes = np.unique(y_)
        if classes.size == 1:
            self.constant_ = int(classes[0])
            return self
        self.constant_ = None
        fitted = self._call("fit", X_, y_)
        if fitted is not self.plugin:
            raise PluginError(
                f"classifier plugin {self.name!r}: fit() must return self, "
                f"got {type(fitted).__name__}"
            )
        return self

    def warm_copy(self) -> CheckedClassifier | None:
        """A copy to fit again from this one's state, when the plugin warm-starts
        (scikit-learn's ``warm_start=True``); None when it would train from scratch anyway.
        A copy, so the fitted model in use (and in the learner's cache) stays as it is."""
        if not getattr(self.plugin, "warm_start", False):
            return None
        return copy.deepcopy(self)

    def _checked_input(self, X: ArrayLike) -> FloatArray:
        if self.n_features_ is None:
            raise RuntimeError(f"classifier {self.name!r} is used before fit()")
        X_ = np.asarray(X, dtype=np.float64)
        if X_.ndim != 2 or X_.shape[1] != self.n_features_:
            raise ValueError(
                f"classifier {self.name!r} was fitted on {self.n_features_} feature(s) per "
                f"row; got input of shape {X_.shape}"
            )
        return X_

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        X_ = self._checked_input(X)
        n = X_.shape[0]
        if self.constant_ is not None:
            out = np.zeros((n, 2))
            out[:, self.constant_] = 1.0
            return out
        proba = np.asarray(self._call("predict_proba", X_), dtype=np.float64)
        self._check_output("predict_proba", proba, (n, 2))
        return proba

    def member_proba(self, X: ArrayLike) -> FloatArray:
        X_ = self._checked_input(X)
        if self.constant_ is not None:
            return np.full((1, X_.shape[0]), float(self.constant_))
        if not callable(getattr(self.plugin, "member_proba", None)):
            return self.predict_proba(X_)[:, 1][None, :]
        proba = np.asarray(self._call("member_proba", X_), dtype=np.float64)
        k = proba.shape[0] if proba.ndim == 2 else -1
        self._check_output("member_proba", proba, (k, X_.shape[0]))
        return proba

    def _call(self, method: str, X: FloatArray, *rest: Any) -> Any:
        """The plugin's ``method``; an exception in it names the plugin (``fit`` is timed)."""
        limit = self.fit_timeout if method == "fit" else None
        try:
            with time_limit(limit):
                return getattr(self.plugin, method)(X, *rest)
        except TimeLimitExceeded:
            raise PluginError(
                f"classifier plugin {self.name!r}: fit on {len(X)} rows did not finish within "
                f"fit_timeout = {limit:g} s and was stopped"
            ) from None
        except PluginError:
            raise
        except Exception as err:
            raise PluginError(
                f"classifier plugin {self.name!r}: {method} raised {type(err).__name__}: {err}"
            ) from err

    def _check_output(self, method: str, out: FloatArray, shape: tuple[int, int]) -> None:
        """Refuse an answer of the wrong shape, with NaN, or outside [0, 1]."""
        if out.shape != shape or shape[0] < 1:
            raise PluginError(
                f"classifier plugin {self.name!r}: {method} returned shape {out.shape}, "
                f"expected {shape}"
            )
        if not np.isfinite(out).all():
            raise PluginError(f"classifier plugin {self.name!r}: {method} returned NaN or inf")
        if out.min() < -1e-9 or out.max() > 1 + 1e-9:
            raise PluginError(
                f"classifier plugin {self.name!r}: {method} returned values outside [0, 1]"
            )


def seed_keyword(factory: Callable[..., Any]) -> str | None:
    """The keyword a classifier plugin takes its seed by, read from its signature.

    ``random_state`` when it names one: scikit-learn's name, which apl's built-ins take and
    a scikit-learn class registered directly (an entry point to ``xgboost:XGBClassifier``,
    say) only knows. Otherwise ``seed``, apl's own name, which drop-in plugins written to
    it take (and which a factory taking ``**kwargs``, such as a prefixed name's, passes
    on). None for a constructor that names neither: it has no randomness to seed
    (scikit-learn's ``KNeighborsClassifier``, say), and any keyword would be refused.
    """
    try:
        params = inspect.signature(factory).parameters
    except (TypeError, ValueError):  # some builtins and C types have no signature
        return "seed"
    if "random_state" in params:
        return "random_state"
    if "seed" in params or any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return "seed"
    return None


def classifier_factory(
    registry: Registry, name: str, *, fit_timeout: float | None = None, **options: Any
) -> ClassifierFactory:
    """A seed -> :class:`CheckedClassifier` factory for the registered classifier ``name``.

    ``options`` are the plugin's hyperparameters from the config; the seed is passed by
    :func:`seed_keyword`'s name, so the config may not set that option itself. One
    instance is built now, and its ``check_params()`` called where it has one, so a
    missing or broken plugin, or options it rejects, fail before any training starts
    (scikit-learn's rule keeps that check out of a constructor). ``fit_timeout`` bounds
    each ``fit``.
    """
    keyword = seed_keyword(registry.load("classifiers", name))
    if keyword is not None and keyword in options:
        raise PluginError(
            f"classifier plugin {name!r}: its options set {keyword!r}, which apl sets itself "
            "(from the run's seed, one per predicate); drop it"
        )

    def build(seed: int) -> Any:
        seeded = {} if keyword is None else {keyword: seed}
        return registry.create("classifiers", name, **seeded, **options)

    check = getattr(build(0), "check_params", None)
    if callable(check):
        check()

    def make(seed: int) -> CheckedClassifier:
        return CheckedClassifier(build(seed), name, fit_timeout)

    return make


def sklearn_classifier(path: str, seed: int = 0, **kwargs: Any) -> Any:
    """Build the estimator class ``path`` names (the ``sklearn:`` prefix).

    ``path`` is ``package.module:Class`` or ``package.module.Class``: a class in
    scikit-learn, in xgboost or lightgbm, or in a user's own importable module. It must be
    a scikit-learn estimator (a subclass of ``sklearn.base.BaseEstimator``): a run's
    config.json names it, and apl builds nothing else from such a name.
    ``kwargs`` go to its constructor unchanged; ``seed`` becomes ``random_state`` when the
    class takes one. A class with a ``probability`` switch (``SVC``, ``NuSVC``) only has
    ``predict_proba`` when it is on, so it defaults to ``probability=True`` unless the
    config says otherwise (scikit-learn 1.9 deprecates the switch with a FutureWarning,
    to be removed in 1.11). A classifier that still has no ``predict_proba`` (``LinearSVC``,
    say) is refused here rather than at its first prediction.
    """
    cls = _estimator_class(path)
    params = inspect.signature(cls).parameters
    for key in kwargs:
        if key not in params:
            close = difflib.get_close_matches(key, list(params), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise PluginError(f"sklearn:{path} has no option {key!r}{hint}")
    if "random_state" in params:
        kwargs.setdefault("random_state", seed)
    if "probability" in params:
        kwargs.setdefault("probability", True)
    estimator = cls(**kwargs)
    if not hasattr(estimator, "predict_proba"):
        raise PluginError(
            f"sklearn:{path} has no predict_proba with options {kwargs}; apl needs class "
            "probabilities, so choose a classifier that has them"
        )
    return estimator


def _estimator_class(path: str) -> type:
    """The estimator class ``module:Class`` or ``module.Class``; a PluginError naming
    ``sklearn:path`` when it cannot be imported or is not a scikit-learn estimator."""
    from sklearn.base import BaseEstimator  # scikit-learn loads only for this prefix

    module_name, colon, class_name = path.partition(":")
    if not colon:
        module_name, _, class_name = path.rpartition(".")
    if not module_name or not class_name:
        raise PluginError(
            f"sklearn:{path}: name a class as module:Class or module.Class, e.g. "
            "sklearn.svm:SVC or sklearn.svm.SVC"
        )
    try:
        module = importlib.import_module(module_name)
    except Exception as err:  # whatever a module's import raises, one line naming it
        raise PluginError(f"sklearn:{path}: cannot import it: {type(err).__name__}: {err}") from err
    cls = getattr(module, class_name, None)
    if cls is None:
        raise PluginError(f"sklearn:{path}: {module_name} has no attribute {class_name!r}")
    if not (isinstance(cls, type) and issubclass(cls, BaseEstimator)):
        raise PluginError(
            f"sklearn:{path} is not a scikit-learn estimator class (a subclass of "
            "sklearn.base.BaseEstimator)"
        )
    return cls
