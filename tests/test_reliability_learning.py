"""Learning that fails: a run never ends because one model cannot be learned.

The authors' code ends a whole run when one ensemble member does not converge within its
retries. In apl such a member is dropped with a warning and the ensemble goes on with the
members that did (all failing: it keeps the one with the lowest loss), and a sampler that
cannot be learned is dropped with a warning (its operator samples uniformly within the
controller's bounds). Each case is forced here: by a loss threshold no member can meet,
by a threshold half of them meet, and by a partition whose states are NaN.
tests/test_classifiers.py has the unit tests of the retries themselves.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from reliability_support import FAST_ARGS, apl_here, fast_toml, metrics

from apl.domains.pickplace1d import PickPlace1D
from apl.learner import demonstrations
from apl.learning.classifier import CheckedClassifier
from apl.learning.dataset import Transition
from apl.learning.operator_learning import Partition, Segment, learn_operators
from apl.learning.sampler_learning import GaussianSampler, learn_samplers
from apl.plugins.classifiers.neural import MLPEnsemble
from apl.structs import State


def _data(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    X = np.random.default_rng(3).uniform(0, 1, size=(n, 2))
    return X, (X.sum(axis=1) > 1).astype(np.int64)


def test_members_that_do_not_converge_are_dropped_and_the_others_kept(
    caplog: pytest.LogCaptureFixture,
) -> None:
    """Half the members miss the loss threshold: the ensemble is exactly the other half.
    (Adam, whose batched members equal lone ones exactly; L-BFGS's equal them up to float
    rounding, which can move a member across the median threshold.)"""
    X, y = _data()
    settings = {"max_iter": 40, "max_tries": 1, "solver": "adam"}
    alone = [MLPEnsemble(n_members=1, fail_loss=np.inf, random_state=i, **settings).fit(X, y)
             for i in range(6)]  # fmt: skip
    losses = np.array([m.train_loss_[0] for m in alone])
    threshold = float(np.median(losses))
    both_classes = [0 < (m.member_proba(X) > 0.5).mean() < 1 for m in alone]
    converged = [i for i in range(6) if losses[i] <= threshold and both_classes[i]]
    assert 0 < len(converged) < 6
    with caplog.at_level(logging.WARNING):
        ensemble = MLPEnsemble(
            n_members=6, fail_loss=threshold, fail_gap=-np.inf, random_state=0, **settings
        )
        ensemble.fit(X, y)
    assert f"dropped, {len(converged)} of 6 members remain" in caplog.text
    expected = np.concatenate([alone[i].member_proba(X) for i in converged])
    np.testing.assert_allclose(ensemble.member_proba(X), expected, atol=1e-5)


def test_a_run_in_which_no_member_ever_converges_goes_on_to_its_end(tmp_path: Path) -> None:
    """A loss below zero is impossible and no peer gap excuses it: every member of every
    fit fails its two tries."""
    options = (
        "\n[classifier_options]\nmax_iter = 50\nn_members = 2\nmax_tries = 2\n"
        "fail_loss = -1.0\nfail_gap = -inf\n"
    )
    toml = fast_toml(tmp_path, ensemble=False)
    toml.write_text(toml.read_text() + options)
    result = apl_here("learn", *FAST_ARGS, "--config", toml, "--out", tmp_path / "run")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["done"] is True
    assert len(metrics(tmp_path / "run")) == 5
    for where in (result.stderr, (tmp_path / "run" / "log.txt").read_text()):
        warned = [line for line in where.splitlines() if "failed to train in 2 tries" in line]
        assert warned and all(
            "all failed: keeping the one with the lowest loss" in w for w in warned
        )


def _poisoned(partition: Partition) -> Partition:
    """The partition with every block's features NaN, as a broken simulator would give."""

    def poison(state: State) -> State:
        return State({o: np.full(o.type.dim, np.nan) if o.type.name == "block" else state[o]
                      for o in state})  # fmt: skip

    return Partition(
        partition.operator,
        tuple(
            Segment(Transition(poison(s.transition.state), s.transition.action,
                               s.transition.next_state), s.objects)
            for s in partition.segments
        ),
    )  # fmt: skip


def test_a_sampler_that_cannot_be_learned_is_dropped_with_a_warning(
    caplog: pytest.LogCaptureFixture,
) -> None:
    d = PickPlace1D()
    partitions = learn_operators(
        demonstrations(d, 5, seed=0), d.predicates, d.expert_interpretation(), min_data=2
    )
    assert len(partitions) >= 2
    broken = [_poisoned(partitions[0]), *partitions[1:]]
    with caplog.at_level(logging.WARNING):
        operators = learn_samplers(broken, seed=0, n_iter=50)
    assert [op.name for op in operators] == [p.operator.name for p in partitions]
    assert operators[0].sampler is None
    assert f"operator {operators[0].name}: no sampler could be learned" in caplog.text
    assert all(isinstance(op.sampler, GaussianSampler) for op in operators[1:])
    # the operator still plans: it samples uniformly within its controller's bounds
    segment = partitions[0].segments[0]
    ground = operators[0].ground(segment.objects)
    action = ground.sample_action(segment.transition.state, np.random.default_rng(0))
    low, high = np.array(action.controller.low), np.array(action.controller.high)
    assert np.all((low <= action.params) & (np.array(action.params) <= high))


def test_nan_training_inputs_are_blamed_on_the_data_not_the_plugin() -> None:
    X, y = _data()
    X[3, 1] = np.nan
    with pytest.raises(ValueError, match="training inputs contain NaN or inf"):
        CheckedClassifier(MLPEnsemble(max_iter=10), "ensemble").fit(X, y)
