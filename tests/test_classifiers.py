"""Predicate-classifier plugins: the contract, its guard, the built-ins and the drop-in example."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from apl.learning.classifier import classifier_factory
from apl.plugins.classifiers.neural import MLPEnsemble
from apl.registry import PluginError, Registry
from apl.testing import check_classifier

ROOT = Path(__file__).resolve().parents[1]
SVC = "sklearn:sklearn.svm.SVC"
# scikit-learn 1.9 deprecates SVC(probability=True); apl still uses it (see sklearn_classifier)
pytestmark = pytest.mark.filterwarnings("ignore:The `probability` parameter:FutureWarning")


@pytest.fixture(scope="module")
def registry() -> Registry:
    return Registry.discover(use_env=False)


def _data(n: int = 60, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(size=(n, 4))
    return X, (X[:, 0] > X[:, 1]).astype(int)


BUILT_INS = sorted(Registry.discover(use_env=False).names("classifiers"))


@pytest.mark.parametrize("name", [*BUILT_INS, SVC])
def test_every_registered_classifier_passes_check_classifier(registry: Registry, name: str) -> None:
    check_classifier(classifier_factory(registry, name)(0).plugin)


@pytest.mark.parametrize("name", ["forest", SVC])
def test_the_guard_itself_passes_check_classifier(registry: Registry, name: str) -> None:
    check_classifier(classifier_factory(registry, name)(0))


def test_the_drop_in_example_loads_and_passes(tmp_path: Path) -> None:
    registry = Registry.discover(plugin_dirs=[ROOT / "examples" / "plugins"], use_env=False)
    assert "knn" in registry.names("classifiers")
    assert registry.sources["classifiers"]["knn"].startswith("file ")
    check_classifier(registry.create("classifiers", "knn", seed=0, n_neighbors=3))
    check_classifier(classifier_factory(registry, "knn")(0))


def test_sklearn_prefix_passes_options_and_seed(registry: Registry) -> None:
    svc = registry.create("classifiers", SVC, seed=7, C=3.0)
    assert (svc.C, svc.random_state, svc.probability) == (3.0, 7, True)
    forest = registry.create(
        "classifiers", "sklearn:sklearn.ensemble.RandomForestClassifier", seed=2, n_estimators=5
    )
    assert (forest.n_estimators, forest.random_state) == (5, 2)
    with pytest.raises(PluginError, match="LinearSVC has no predict_proba"):
        registry.create("classifiers", "sklearn:sklearn.svm.LinearSVC")
    with pytest.raises(PluginError, match=r"os\.path is not a scikit-learn estimator class"):
        registry.create("classifiers", "sklearn:os.path")


_BROKEN = """
import numpy as np
import apl.registry

@apl.registry.plugin("classifiers", "no_proba")
class NoProba:
    def __init__(self, seed=0): pass
    def fit(self, X, y): return self

@apl.registry.plugin("classifiers", "flat_proba")
class FlatProba(NoProba):
    def predict_proba(self, X): return np.full(len(X), 0.5)

@apl.registry.plugin("classifiers", "nan_proba")
class NanProba(NoProba):
    def predict_proba(self, X): return np.full((len(X), 2), np.nan)

@apl.registry.plugin("classifiers", "fit_returns_none")
class FitReturnsNone(NanProba):
    def fit(self, X, y): return None
"""


@pytest.fixture
def broken_registry(tmp_path: Path) -> Registry:
    (tmp_path / "broken.py").write_text(_BROKEN)
    return Registry.discover(plugin_dirs=[tmp_path], use_env=False)


@pytest.mark.parametrize(
    ("name", "when", "message"),
    [
        ("no_proba", "create", "has no predict_proba"),
        ("flat_proba", "predict", r"returned shape \(60,\), expected \(60, 2\)"),
        ("nan_proba", "predict", "NaN"),
        ("fit_returns_none", "fit", "fit\\(\\) must return self"),
    ],
)
def test_a_broken_plugin_is_refused_with_its_name(
    broken_registry: Registry, name: str, when: str, message: str
) -> None:
    X, y = _data()
    make = classifier_factory(broken_registry, name)
    with pytest.raises(PluginError, match=rf"'{name}'.*{message}"):
        clf = make(0)
        assert when != "create"
        clf.fit(X, y)
        assert when != "fit"
        clf.predict_proba(X)


def test_check_classifier_names_the_failed_subcheck(broken_registry: Registry) -> None:
    plugin = broken_registry.load("classifiers", "fit_returns_none")
    with pytest.raises(AssertionError, match=r"check_classifier\[fit_returns_self\]"):
        check_classifier(plugin())
    with pytest.raises(AssertionError, match=r"check_classifier\[predict_proba_shape\]"):
        check_classifier(broken_registry.load("classifiers", "flat_proba")())
    with pytest.raises(AssertionError, match=r"check_classifier\[methods\]"):
        check_classifier(broken_registry.load("classifiers", "no_proba")())


class _Unseeded:
    """Learns check_classifier's boundary x0 + x1 = 1 with unseeded noise, and never checks
    its input width: check_classifier must catch both."""

    noise_: np.ndarray

    def fit(self, X: np.ndarray, y: np.ndarray) -> _Unseeded:
        self.noise_ = 1e-3 * np.random.default_rng().normal(size=(X.shape[1],))
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        z = X[:, 0] + X[:, 1] - 1.0 + X[:, : len(self.noise_)] @ self.noise_
        p = 1 / (1 + np.exp(-50 * z))
        return np.stack([1 - p, p], axis=1)


def test_check_classifier_catches_nondeterminism() -> None:
    with pytest.raises(AssertionError, match=r"check_classifier\[deterministic\]"):
        check_classifier(_Unseeded())


def test_check_classifier_catches_a_missing_width_check() -> None:
    class Seeded(_Unseeded):
        def fit(self, X: np.ndarray, y: np.ndarray) -> Seeded:
            self.noise_ = np.zeros(X.shape[1])
            return self

    with pytest.raises(AssertionError, match=r"check_classifier\[input_width\]"):
        check_classifier(Seeded())


@pytest.mark.parametrize("name", ["ensemble", "mlp", "forest", SVC])
def test_one_class_data_skips_training_and_predicts_that_class(
    registry: Registry, name: str
) -> None:
    X, _ = _data(20)
    clf = classifier_factory(registry, name)(0)
    for label in (0, 1):
        proba = clf.fit(X, np.full(20, label)).predict_proba(X[:5])
        assert proba.tolist() == [[1.0 - label, float(label)]] * 5
        assert clf.member_proba(X[:5]).shape == (1, 5)
    assert not hasattr(clf.plugin, "n_features_in_") and not hasattr(clf.plugin, "forest_")
    with pytest.raises(ValueError, match=f"'{name}' was fitted on 4 feature"):
        clf.predict_proba(X[:, :3])


def test_guard_falls_back_to_one_member_without_member_proba(registry: Registry) -> None:
    X, y = _data()
    clf = classifier_factory(registry, SVC)(0).fit(X, y)
    np.testing.assert_allclose(clf.member_proba(X)[0], clf.predict_proba(X)[:, 1])


@pytest.mark.parametrize(("solver", "atol"), [("adam", 1e-5), ("lbfgs", 1e-3)])
def test_batched_ensemble_equals_a_loop_over_members(solver: str, atol: float) -> None:
    """Members trained in one batch are those trained alone: exactly so for Adam, and up to
    float32 rounding for L-BFGS, whose line searches amplify the batched kernels' last-bit
    differences (about 5e-6 after 5 iterations, 2e-4 at convergence)."""
    X, y = _data()
    kw: dict[str, Any] = {"max_iter": 200, "solver": solver}
    batched = MLPEnsemble(n_members=3, random_state=5, **kw).fit(X, y)
    looped = [MLPEnsemble(n_members=1, random_state=5 + i, **kw).fit(X, y) for i in range(3)]
    in_twos = MLPEnsemble(n_members=3, random_state=5, batch_rows=2 * len(X), **kw).fit(X, y)
    expected = np.concatenate([m.member_proba(X) for m in looped])
    np.testing.assert_allclose(batched.member_proba(X), expected, atol=atol)
    np.testing.assert_allclose(in_twos.member_proba(X), expected, atol=atol)
    np.testing.assert_allclose(
        batched.predict_proba(X)[:, 1], batched.member_proba(X).mean(axis=0), atol=1e-12
    )


def test_members_train_on_their_own_class_balanced_subsets() -> None:
    X, y = _data(n=200)
    y = (X[:, 0] > 0.9).astype(int)  # about 20 positives: the rare class
    ensemble = MLPEnsemble(n_members=3, common_per_rare=2.0, bootstrap=False)
    ensemble.low_, ensemble.scale_ = np.zeros(4), np.ones(4)
    _, ys, ws = ensemble._distinct(X, y).members([0, 1, 2])
    n_rare = int(y.sum())
    counts = ws * (3 * n_rare)  # each member's weights are its rows' counts over 3 n_rare
    torch.testing.assert_close(counts, counts.round())
    assert (counts.sum(dim=1) == 3 * n_rare).all()
    assert ((counts * ys).sum(dim=1) == n_rare).all()  # every rare example, in every member
    drawn = [set(np.flatnonzero(member).tolist()) for member in counts.numpy()]
    assert drawn[0] != drawn[1] != drawn[2]  # distinct draws
    _, _, again = ensemble._distinct(X, y).members([0, 1, 2])
    assert torch.equal(again, ws)  # drawn from the members' seeds only
    ensemble.common_per_rare = None
    _, _, every_row = ensemble._distinct(X, y).members([0, 1])
    torch.testing.assert_close(every_row, torch.full((2, 200), 1 / 200, dtype=torch.float64))
    with pytest.raises(ValueError, match="common_per_rare must be > 0"):
        MLPEnsemble(common_per_rare=0.0).fit(X, y)


def test_bootstrap_members_train_on_their_own_resamples_and_disagree_more() -> None:
    """With ``bootstrap`` each member trains on n rows drawn with replacement by its seed
    (on top of any balancing): integer counts summing to n, about a third of the rows
    out of its bag, a different bag per member. Off the data, such members disagree more
    than members trained on every row, which is what the entropy policy asks about."""
    X, y = _data(n=200)
    ensemble = MLPEnsemble(n_members=3, bootstrap=True)
    ensemble.low_, ensemble.scale_ = np.zeros(4), np.ones(4)
    _, _, ws = ensemble._distinct(X, y).members([0, 1, 2])
    counts = ws * 200
    torch.testing.assert_close(counts, counts.round())
    assert (counts.sum(dim=1) == 200).all()
    out_of_bag = (counts == 0).double().mean(dim=1)
    assert ((out_of_bag > 0.25) & (out_of_bag < 0.45)).all()  # about (1 - 1/n)^n = 0.37
    assert not torch.equal(counts[0], counts[1])
    _, _, again = ensemble._distinct(X, y).members([0, 1, 2])
    assert torch.equal(again, ws)
    ensemble.common_per_rare = 1.0  # balanced first, then resampled from the balanced rows
    _, _, balanced = ensemble._distinct(X, y).members([0])
    n_rare = int(min(y.sum(), (1 - y).sum()))
    drawn = balanced * 2 * n_rare  # whole counts: 2 n_rare rows drawn, not 200
    torch.testing.assert_close(drawn, drawn.round())

    def unsure(bootstrap: bool) -> float:
        fitted = MLPEnsemble(n_members=5, bootstrap=bootstrap).fit(*_data())
        assert fitted.train_loss_.max() < fitted.tol  # each member fits its own bag
        p = np.clip(fitted.predict_proba(_data(n=2000, seed=5)[0])[:, 1], 1e-12, 1 - 1e-12)
        return float((-(p * np.log(p) + (1 - p) * np.log(1 - p)) > 0.005).mean())

    assert unsure(bootstrap=True) > 1.2 * unsure(bootstrap=False)
    with pytest.raises(ValueError, match="bootstrap must be true or false"):
        MLPEnsemble(bootstrap="yes").fit(X, y)


def test_repeated_rows_train_as_one_weighted_row() -> None:
    """The ensemble trains on distinct rows weighted by their counts: its training loss
    is the mean over the repeated rows, and the per-row tolerance holds on every one."""
    X, y = _data(n=60)
    Xr, yr = np.concatenate([X, X[:25], X[:10]]), np.concatenate([y, y[:25], y[:10]])
    clf = MLPEnsemble(n_members=3, random_state=3, bootstrap=False).fit(Xr, yr)
    Xs, _, ws = clf._distinct(Xr, yr).members([0])
    assert Xs.shape[1] == 60 and float(ws.max()) == pytest.approx(3 / 95)
    p = clf.member_proba(Xr)
    row_losses = -np.log(np.where(yr > 0, p, 1.0 - p))
    np.testing.assert_allclose(clf.train_loss_, row_losses.mean(axis=1), rtol=1e-3, atol=1e-6)
    assert row_losses.max() < clf.tol


def test_numpy_inference_equals_the_torch_forward_pass() -> None:
    X, y = _data()
    clf = MLPEnsemble(n_members=3, max_iter=200, random_state=1).fit(X, y)
    logits = MLPEnsemble._forward(clf.params_, clf._tensor(X).expand(3, *X.shape))
    np.testing.assert_allclose(clf.member_proba(X), torch.sigmoid(logits).numpy(), atol=1e-5)


def test_warm_start_continues_from_the_previous_weights() -> None:
    X, y = _data()
    X2, y2 = _data(n=80, seed=1)
    # Adam: learning rate 0 below makes a fit that only re-expresses the weights
    warm = MLPEnsemble(
        n_members=3, max_iter=400, warm_start=True, warm_iter=50, random_state=2, solver="adam"
    )
    warm.fit(X, y)
    first = [p.clone() for p in warm.params_]
    before = warm.member_proba(X2)
    renormalised = MLPEnsemble(
        n_members=3, warm_start=True, warm_iter=1, learning_rate=0.0, solver="adam"
    )
    renormalised.__dict__.update({k: v for k, v in warm.__dict__.items() if k.endswith("_")})
    renormalised.fit(X2, y2)  # new input range, weights re-expressed, no learning
    np.testing.assert_allclose(renormalised.member_proba(X2), before, atol=1e-4)
    warm.fit(X2, y2)
    assert warm.n_iter_ <= 50  # continued: no fresh 400-step fit
    assert any(not torch.equal(a, b) for a, b in zip(first, warm.params_, strict=True))
    cold = MLPEnsemble(n_members=3, max_iter=400, random_state=2, solver="adam").fit(X, y)
    assert cold.fit(X2, y2).n_iter_ > 50  # the default refits from scratch


def test_members_that_never_train_are_dropped_not_fatal(caplog: pytest.LogCaptureFixture) -> None:
    X, y = _data()
    with caplog.at_level(logging.WARNING):
        clf = MLPEnsemble(
            n_members=3, max_iter=50, max_tries=2, fail_loss=-1.0, fail_gap=-np.inf
        ).fit(X, y)
    assert clf.member_proba(X).shape == (1, len(X))  # the best failed member is kept
    assert "failed to train in 2 tries" in caplog.text and "all failed" in caplog.text
    assert "loss above fail_loss" in caplog.text  # the warning names the rule that failed them
    good = MLPEnsemble(n_members=3, max_iter=1000, fail_loss=0.5).fit(X, y)
    assert good.member_proba(X).shape == (3, len(X))


def test_failed_members_are_retrained_with_fresh_weights() -> None:
    X, y = _data()
    # 30 Adam steps from N(0, 1) weights rarely reach a loss of 0.3: some members need
    # retries (L-BFGS gets there in fewer, so Adam makes the failures to retry)
    kw: dict[str, Any] = {"n_members": 10, "max_iter": 30, "random_state": 0, "solver": "adam"}
    clf = MLPEnsemble(fail_loss=0.3, max_tries=5, **kw).fit(X, y)
    once = MLPEnsemble(fail_loss=np.inf, max_tries=1, **kw).fit(X, y)
    assert clf.train_loss_.max() <= 0.3 or len(clf.train_loss_) < 10
    assert clf.train_loss_.mean() < once.train_loss_.mean()


def test_members_at_the_noise_floor_of_noisy_labels_are_kept(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """A quarter of the labels flipped: no member can get below ``fail_loss`` without
    memorising (the noise's entropy is 0.56 nats), and each fits about as well as its
    peers, so none has failed; kept, they learn the rule under the noise. (With the threshold
    alone, ``fail_gap = -inf``, these members fail and all but one or two are dropped.)"""
    rng = np.random.default_rng(0)
    X, X_test = rng.uniform(size=(1000, 2)), rng.uniform(size=(1000, 2))
    truth = X[:, 0] > X[:, 1]
    y = np.where(rng.uniform(size=len(X)) < 0.25, ~truth, truth).astype(int)
    with caplog.at_level(logging.WARNING):
        clf = MLPEnsemble(n_members=5, max_tries=2, random_state=0).fit(X, y)
    assert "failed to train" not in caplog.text
    assert len(clf.train_loss_) == 5
    assert (clf.train_loss_ > clf.fail_loss).sum() >= 3  # the threshold alone fails these
    agree = (clf.predict_proba(X_test)[:, 1] > 0.5) == (X_test[:, 0] > X_test[:, 1])
    assert agree.mean() > 0.9  # a constant guess: 0.5


def test_forest_members_are_its_trees(registry: Registry) -> None:
    X, y = _data()
    forest = registry.create("classifiers", "forest", random_state=0, n_estimators=7).fit(X, y)
    members = forest.member_proba(X)
    assert members.shape == (7, len(X))
    np.testing.assert_allclose(members.mean(axis=0), forest.predict_proba(X)[:, 1])
