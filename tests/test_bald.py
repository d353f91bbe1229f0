"""The ``bald`` query policy: it asks exactly the atoms whose BALD score, the
mutual information between the answer and the ensemble member, exceeds α; it tells the
members' disagreement from their shared doubt, which entropy does not; a run builds it at
the config's α; and a classifier without members is refused in one line.

The classifier plugin here (:class:`Members`) answers each input row with members'
probabilities the test sets, behind apl's own guard, so every score is known in advance.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pytest
from reliability_support import apl_here, one_line_error

from apl.abstraction import all_ground_atoms
from apl.config import LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.explore.query import BaldQuery, EntropyQuery, mutual_information
from apl.learning.classifier import CheckedClassifier, FloatArray
from apl.learning.features import features, input_width
from apl.learning.interpretation import LearnedInterpretation
from apl.loop import build
from apl.registry import Registry
from apl.structs import GroundAtom, Predicate, State

DOMAIN = PickPlace1D()

#: three members' P(true), and the BALD score worked out by hand in nats:
#: H(mean) - mean(H(member)), H(p) = -p ln p - (1 - p) ln(1 - p)
KNOWN = [
    ((0.5, 0.5, 0.5), 0.0),  # all unsure alike: entropy ln 2, nothing to learn from members
    ((0.0, 1.0, 0.5), 0.4621),
    ((0.01, 0.99, 0.01), 0.5828),
    ((0.9, 0.9, 0.9), 0.0),
    ((0.8, 0.9, 1.0), 0.0499),
    ((0.6, 0.9, 0.99), 0.1045),
    ((0.3, 0.7, 0.5), 0.0549),
]


class Members:
    """A classifier plugin whose members' P(true) for each input row the test sets."""

    def __init__(self, rows: Mapping[bytes, Sequence[float]]) -> None:
        self.rows = rows

    def fit(self, X: FloatArray, y: np.ndarray) -> Members:
        return self

    def member_proba(self, X: FloatArray) -> FloatArray:
        return np.array([self.rows[row.tobytes()] for row in X], dtype=np.float64).T

    def predict_proba(self, X: FloatArray) -> FloatArray:
        p = self.member_proba(X).mean(axis=0)
        return np.column_stack([1.0 - p, p])


def dealt(state: State, members: Mapping[GroundAtom, Sequence[float]]) -> LearnedInterpretation:
    """An interpretation whose members say ``members[atom]`` about each atom of ``state``."""
    rows: dict[Predicate, dict[bytes, Sequence[float]]] = {p: {} for p in DOMAIN.predicates}
    for atom, probabilities in members.items():
        row = features(state, [atom.objects], atom.predicate.types)[0]
        rows[atom.predicate][row.tobytes()] = probabilities
    fitted = {}
    for pred in DOMAIN.predicates:
        guard = CheckedClassifier(Members(rows[pred]), f"members-{pred.name}")
        fitted[pred] = guard.fit(np.zeros((2, input_width(pred.types))), np.array([0, 1]))
    return LearnedInterpretation(fitted)


@pytest.fixture
def state() -> State:
    """A PickPlace1D state with seven ground atoms, one for each row of KNOWN."""
    return next(t.init for t in DOMAIN.sample_tasks("test", 10, 0) if len(t.init.objects) == 5)


def test_bald_asks_exactly_the_atoms_whose_score_is_above_alpha(state: State) -> None:
    atoms = all_ground_atoms(DOMAIN.predicates, state.objects)
    assert len(atoms) == len(KNOWN)
    rng = np.random.default_rng(0)
    for trial in range(10):  # the known members dealt to the atoms in many orders
        order = rng.permutation(len(atoms)) if trial else np.arange(len(atoms))
        deal = {atoms[i]: KNOWN[k] for k, i in enumerate(order)}
        interp = dealt(state, {a: members for a, (members, _) in deal.items()})
        scores = mutual_information(state, atoms, interp)
        np.testing.assert_allclose(scores, [deal[a][1] for a in atoms], atol=1e-4)
        assert (scores <= interp.entropy(state, atoms) + 1e-12).all()
        for alpha in (0.04, 0.05, 0.1, 0.5, 0.6, 0.6931):
            asked = BaldQuery(alpha)(state, atoms, interp, rng)
            assert asked == [a for a in atoms if deal[a][1] > alpha], (alpha, deal)
    with pytest.raises(ValueError, match="alpha"):
        BaldQuery(0.7)


def test_bald_leaves_the_doubt_members_share_to_entropy(state: State) -> None:
    """Members that agree on 0.5 (label noise, say) make entropy ask and BALD not; members
    that disagree make both ask."""
    atoms = all_ground_atoms(DOMAIN.predicates, state.objects)
    agree = dealt(state, dict.fromkeys(atoms, (0.5, 0.5, 0.5)))
    disagree = dealt(state, dict.fromkeys(atoms, (0.0, 1.0, 0.5)))
    rng = np.random.default_rng(0)
    assert EntropyQuery(0.05)(state, atoms, agree, rng) == atoms
    assert BaldQuery(0.05)(state, atoms, agree, rng) == []
    assert BaldQuery(0.05)(state, atoms, disagree, rng) == atoms
    assert BaldQuery(0.05)(state, [], disagree, rng) == []


def test_a_run_builds_bald_at_its_alpha(tmp_path: Path) -> None:
    config = LearnConfig(query_policy="bald", alpha=0.2)
    policy = build(config, Registry.discover(use_env=False), tmp_path).query_policy
    assert isinstance(policy, BaldQuery) and policy.alpha == 0.2


#: a drop-in classifier with no members: predict_proba only
SINGLE = """
import numpy as np

import apl.registry


@apl.registry.plugin("classifiers", "single")
class Single:
    def __init__(self, seed=0):
        self.seed = seed

    def fit(self, X, y):
        return self

    def predict_proba(self, X):
        return np.full((len(X), 2), 0.5)
"""


def test_a_classifier_without_members_is_refused_in_one_line(tmp_path: Path) -> None:
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "single.py").write_text(SINGLE)
    run = tmp_path / "run"
    error = one_line_error(
        apl_here("learn", "--plugins", plugins, "--classifier", "single", "--query-policy",
                 "bald", "--out", run)
    )  # fmt: skip
    assert "query policy 'bald' needs a classifier with ensemble members" in error
    assert "classifier 'single' has none" in error
    assert not run.exists()
