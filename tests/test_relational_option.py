"""The neural ensemble's ``relational`` option (docs/deviations.md).

By default a predicate with two arguments of one type (Blocks' ``On``) gets its arguments'
features and their differences, min-max scaled; with ``relational = false`` in a run's
``[classifier_options]`` its classifier gets the concatenated argument features only, as
the paper and the authors' code do. Rows are built the same way either way
(:func:`apl.learning.features.features`); what reaches the plugin differs.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from apl.abstraction import all_ground_atoms
from apl.domains.blocks import Blocks
from apl.domains.blocks.world import SYMBOLS
from apl.domains.pybullet_world.tabletop import ON
from apl.learner import demonstrated_states
from apl.learning.classifier import CheckedClassifier, classifier_factory
from apl.learning.dataset import AtomDataset, new_classifier, train_classifiers
from apl.learning.features import input_width
from apl.registry import Registry

REGISTRY = Registry.discover(use_env=False)
#: a small ensemble, so that the fits stay quick; the option is what the tests vary
SMALL: dict[str, Any] = {"n_members": 3, "max_iter": 50, "hidden": [8]}


@pytest.fixture(scope="module")
def data() -> Iterator[AtomDataset]:
    """The expert's label of every atom of the states of three demonstrations."""
    blocks = Blocks()
    expert = blocks.expert_interpretation()
    labelled = AtomDataset()
    for state in demonstrated_states(blocks, "demo", 3, 0):
        for atom in all_ground_atoms(blocks.predicates, state.objects):
            labelled.add(state, atom, bool(expert[atom.predicate](state, [atom.objects])[0]))
    yield labelled
    blocks.close()


class Spy:
    """A plugin that records the rows it is given and says it takes no relational columns."""

    relational = False

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def fit(self, X: np.ndarray, y: np.ndarray) -> Spy:
        self.seen.append(X)
        return self

    def predict_proba(self, X: np.ndarray) -> np.ndarray:
        self.seen.append(X)
        return np.full((len(X), 2), 0.5)

    def member_proba(self, X: np.ndarray) -> np.ndarray:
        self.seen.append(X)
        return np.full((2, len(X)), 0.5)


def test_without_relational_columns_the_plugin_sees_the_concatenated_features(
    data: AtomDataset,
) -> None:
    """On fit and on every prediction the plugin gets the first 10 columns of ``On``'s
    15-column rows as they are: the two blocks' features, no differences."""
    spy = Spy()
    X, y = data.xy(ON)
    assert X.shape[1] == input_width(ON.types) == 15
    classifier = new_classifier(lambda seed: CheckedClassifier(spy, "spy"), 0, ON.types)
    classifier.fit(X, y)
    classifier.predict_proba(X)
    assert classifier.member_proba(X).shape == (2, len(X))
    assert len(spy.seen) == 3
    for rows in spy.seen:
        np.testing.assert_array_equal(rows, X[:, :10])


@pytest.mark.parametrize(("relational", "width"), [(True, 15), (False, 10)])
def test_the_ensembles_input_width_follows_the_option(
    data: AtomDataset, relational: bool, width: int
) -> None:
    """Through the registry and the config's options, as a run builds it: ``On``'s
    ensemble is fitted on 15 columns by default and on the concatenation's 10 with
    ``relational = false``; predicates without two arguments of one type are fitted on
    their arguments' features under both."""
    options: dict[str, Any] = {**SMALL} if relational else {**SMALL, "relational": False}
    factory = classifier_factory(REGISTRY, "ensemble", **options)
    learned = train_classifiers(data, [ON, SYMBOLS.holding], factory, 0)
    on = learned[ON].classifier
    assert isinstance(on, CheckedClassifier) and on.n_features_ == 15
    assert on.plugin.n_features_in_ == width
    holding = learned[SYMBOLS.holding].classifier
    assert isinstance(holding, CheckedClassifier)
    assert holding.plugin.n_features_in_ == input_width(SYMBOLS.holding.types) == 9
    state = data.examples[0].state
    pairs = [atom.objects for atom in all_ground_atoms([ON], state.objects)]
    assert learned[ON].proba(state, pairs).shape == (len(pairs),)


def test_the_option_is_true_or_false() -> None:
    with pytest.raises(ValueError, match="relational must be true or false, got 'no'"):
        classifier_factory(REGISTRY, "ensemble", relational="no")
