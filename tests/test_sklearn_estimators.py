"""The built-in classifiers are scikit-learn estimators, and any estimator is a plugin.

scikit-learn's own conformance suite runs on ``MLPEnsemble`` and ``RandomForest`` through
``parametrize_with_checks``, every check as its own test. None is expected to fail; two skip
themselves here: ``check_array_api_input`` (it needs ``SCIPY_ARRAY_API=1`` and an array-API
library; the classifiers compute in numpy and torch) and the pandas half of
``check_classifier_data_not_an_array`` (pandas is not installed), and the DataFrame
feature-name checks are not generated without pandas.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reliability_support import apl_here, fast_toml, metrics
from sklearn.base import clone, is_classifier
from sklearn.model_selection import GridSearchCV, cross_val_score
from sklearn.utils.estimator_checks import parametrize_with_checks

from apl.learning.classifier import classifier_factory, seed_keyword
from apl.plugins.classifiers.forest import RandomForest
from apl.plugins.classifiers.neural import MLPEnsemble, single_mlp
from apl.registry import PluginError, Registry

#: small enough that scikit-learn's ~55 checks (several fits each) take seconds
FAST = {"ensemble": {"n_members": 2, "max_iter": 100}, "mlp": {"max_iter": 100},
        "forest": {"n_estimators": 5}}  # fmt: skip


@pytest.fixture(scope="module")
def registry() -> Registry:
    return Registry.discover(use_env=False)


def _data(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    X = rng.uniform(size=(n, 3))
    return X, (X[:, 0] > X[:, 1]).astype(np.int64)


@parametrize_with_checks([MLPEnsemble(**FAST["ensemble"]), RandomForest(**FAST["forest"])])
def test_scikit_learns_estimator_checks(estimator: Any, check: Any) -> None:
    check(estimator)


@pytest.mark.parametrize("name", sorted(FAST))
def test_a_built_in_works_with_scikit_learns_tools(registry: Registry, name: str) -> None:
    """clone, get_params / set_params, cross_val_score and GridSearchCV, on the instance
    apl builds for a predicate (seeded with random_state)."""
    built = classifier_factory(registry, name, **FAST[name])(7).plugin
    assert is_classifier(built) and built.get_params()["random_state"] == 7
    copy = clone(built)
    assert copy is not built and copy.get_params() == built.get_params()
    X, y = _data()
    scores = cross_val_score(copy, X, y, cv=3)
    assert scores.shape == (3,) and scores.min() > 0.7
    grid = GridSearchCV(copy, {"random_state": [0, 1]}, cv=2).fit(X, y)
    assert grid.best_estimator_.get_params()["random_state"] in (0, 1)
    fitted = copy.set_params(random_state=3).fit(X, y)
    assert fitted.n_features_in_ == 3 and fitted.classes_.tolist() == [0, 1]
    assert fitted.predict(X).tolist() == (fitted.predict_proba(X)[:, 1] > 0.5).tolist()
    assert fitted.score(X, y) > 0.9


def test_the_single_mlp_keeps_its_one_member_through_clone() -> None:
    mlp = single_mlp(max_iter=50, random_state=4)
    assert clone(mlp).get_params()["n_members"] == 1
    assert clone(mlp).fit(*_data()).member_proba(_data()[0]).shape == (1, 60)


@pytest.mark.parametrize("name", sorted(FAST))
def test_labels_other_than_0_and_1_give_the_same_model(registry: Registry, name: str) -> None:
    X, y = _data()
    make = classifier_factory(registry, name, **FAST[name])
    numeric = make(0).plugin.fit(X, y)
    named = make(0).plugin.fit(X, np.where(y == 1, "yes", "no"))
    np.testing.assert_array_equal(named.predict_proba(X), numeric.predict_proba(X))
    assert named.classes_.tolist() == ["no", "yes"]
    assert set(named.predict(X)) == {"no", "yes"}


def test_the_constructor_takes_any_value_and_apl_refuses_bad_ones_before_a_run(
    registry: Registry,
) -> None:
    """scikit-learn's rule (no validation in __init__) against apl's (bad options stop a
    run before it starts): the factory apl builds calls check_params on its first instance."""
    odd = MLPEnsemble(hidden=[-1], tol=-1)
    assert clone(odd).get_params()["hidden"] == [-1]
    with pytest.raises(ValueError, match="hidden must list layer widths >= 1"):
        odd.fit(*_data())
    with pytest.raises(ValueError, match="tol must be >= 0"):
        classifier_factory(registry, "ensemble", tol=-1)
    with pytest.raises(ValueError, match="random_state must be an int"):
        MLPEnsemble(random_state=None).fit(*_data())
    with pytest.raises(PluginError, match="options set 'random_state', which apl sets itself"):
        classifier_factory(registry, "ensemble", random_state=3)


_DIRECT = """
import apl.registry
from sklearn.linear_model import LogisticRegression
from sklearn.neighbors import KNeighborsClassifier

@apl.registry.plugin("classifiers", "logistic")
class Logistic(LogisticRegression):
    pass

@apl.registry.plugin("classifiers", "neighbours")
class Neighbours(KNeighborsClassifier):
    pass
"""


def test_a_scikit_learn_class_registered_directly_is_seeded_by_random_state(
    tmp_path: Path,
) -> None:
    """A class registered directly is called with random_state= when it takes one, with no
    seed when it takes none (k-NN), and with seed= when it names seed (apl's own name)."""
    (tmp_path / "direct.py").write_text(_DIRECT)
    registry = Registry.discover(plugin_dirs=[tmp_path], use_env=False)
    assert seed_keyword(registry.load("classifiers", "logistic")) == "random_state"
    assert classifier_factory(registry, "logistic")(9).plugin.random_state == 9
    assert seed_keyword(registry.load("classifiers", "neighbours")) is None
    neighbours = classifier_factory(registry, "neighbours", n_neighbors=3)(9).fit(*_data())
    assert neighbours.plugin.n_neighbors == 3 and neighbours.predict_proba(_data()[0]).shape == (
        60,
        2,
    )
    assert seed_keyword(lambda seed=0: None) == "seed"


_OWN_ESTIMATOR = """
import numpy as np
from sklearn.base import BaseEstimator, ClassifierMixin

class Centroids(ClassifierMixin, BaseEstimator):
    def __init__(self, spread=1.0, random_state=0):
        self.spread = spread
        self.random_state = random_state

    def fit(self, X, y):
        self.classes_ = np.unique(y)
        self.centres_ = np.stack([X[y == c].mean(axis=0) for c in self.classes_])
        self.n_features_in_ = X.shape[1]
        return self

    def predict_proba(self, X):
        if X.shape[1] != self.n_features_in_:
            raise ValueError("wrong width")
        d = -((X[:, None, :] - self.centres_[None]) ** 2).sum(axis=2) / self.spread
        e = np.exp(d - d.max(axis=1, keepdims=True))
        return e / e.sum(axis=1, keepdims=True)

def make():
    return Centroids()
"""


def test_the_sklearn_prefix_takes_any_importable_estimator_class(
    registry: Registry, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "my_estimators.py").write_text(_OWN_ESTIMATOR)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "my_estimators", raising=False)
    for name in (
        "sklearn:my_estimators:Centroids",
        "sklearn:my_estimators.Centroids",
        "my_estimators:Centroids",  # no prefix: a classifier's module:Class is sklearn's
    ):
        clf = classifier_factory(registry, name, spread=2.0)(5)
        assert (type(clf.plugin).__name__, clf.plugin.random_state) == ("Centroids", 5)
        assert clf.plugin.spread == 2.0 and clf.fit(*_data()).predict_proba(_data()[0]).shape == (
            60,
            2,
        )
    svc = registry.create("classifiers", "sklearn:sklearn.svm:SVC", seed=1)
    assert (type(svc).__name__, svc.random_state) == ("SVC", 1)
    refused = {
        "sklearn:my_estimators:make": "my_estimators:make is not a scikit-learn estimator class",
        "sklearn:subprocess:Popen": "subprocess:Popen is not a scikit-learn estimator class",
        "sklearn:no_such_module:X": "cannot import it: ModuleNotFoundError",
        "sklearn:my_estimators:Nope": "my_estimators has no attribute 'Nope'",
        "sklearn:SVC": "name a class as module:Class or module.Class",
        "no_such_module:X": "sklearn:no_such_module:X: cannot import it",
    }
    for name, message in refused.items():
        with pytest.raises(PluginError, match=message):
            registry.create("classifiers", name)


def test_apl_learn_runs_with_an_estimator_named_module_colon_class(tmp_path: Path) -> None:
    """As a user would: ``classifier = "MODULE:CLASS"`` in the config of apl learn (the
    ``sklearn:`` prefix left out)."""
    name = "sklearn.linear_model:LogisticRegression"
    config = fast_toml(tmp_path, f'classifier = "{name}"\n', ensemble=False)
    run = tmp_path / "run"
    args = ["--transitions", "3", "--tasks", "2", "--eval-every", "3", "--json"]
    done = apl_here("learn", "--config", config, *args, "--out", run)
    assert done.returncode == 0, done.stderr[-2000:]
    assert json.loads((run / "config.json").read_text())["classifier"] == name
    assert metrics(run)[-1]["transitions"] == 3


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("sklearn.neighbors:KNeighborsClassifier", "n_neighbors = 1\n"),
        ("sklearn.ensemble:HistGradientBoostingClassifier", "max_iter = 10\n"),
    ],
)
def test_apl_learn_finishes_with_an_estimator_that_uses_openmp(
    tmp_path: Path, name: str, options: str
) -> None:
    """OpenMP estimators (k-NN's pairwise reductions, gradient boosting) run in the loop's
    forked evaluation children after the loop ran them itself: an OpenMP thread pool does
    not survive a fork, and a child that waited for it would hang the run."""
    config = fast_toml(tmp_path, f'classifier = "{name}"\n[classifier_options]\n{options}', False)
    run = tmp_path / "run"
    args = ["--transitions", "12", "--tasks", "4", "--eval-every", "3", "--json"]
    done = apl_here("learn", "--config", config, *args, "--out", run)
    assert done.returncode == 0, done.stderr[-2000:]
    assert [line["transitions"] for line in metrics(run)][-1] == 12
