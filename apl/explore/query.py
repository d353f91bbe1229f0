"""Query policies: which ground atoms of the current state to ask the expert about.

``entropy`` is the paper's policy: every atom whose ensemble entropy exceeds α (natural log,
so α lies in (0, ln 2]; the paper's α = 0.05). ``all`` and ``none`` are the Ask All and Ask
None baselines; ``random`` asks about each atom with probability p (by default the
domain's rate that matches Main's query cost, ``apl.config.MATCHED_RANDOM_QUERY_P``; the
paper's appendix gives 0.03 for its domains). ``bald`` (the paper's suggested remedy for
noisy experts) asks about every atom whose BALD score, the mutual information between
its label and the ensemble member, exceeds the same α: the entropy of the members' mean
less the members' mean entropy, i.e. only the part of the uncertainty that comes from
the members disagreeing (epistemic), not from each member being unsure (aleatoric).

Query policies are plugins (group ``query_policies``): each name above is registered as a
factory here, called with the keyword argument ``context`` (a :class:`QueryContext`) and
the config's ``query_policy_options`` table as further keywords, as a drop-in policy is
(docs/plugins.md). ``entropy`` and ``bald`` take the option ``alpha``, ``random`` the
option ``p``, each winning over the config key of its setting (``alpha``,
``random_query_p``); ``all`` and ``none`` take none.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from apl.config import LearnConfig, check_alpha, check_probability
from apl.learning.classifier import FloatArray
from apl.learning.interpretation import LearnedInterpretation, binary_entropy
from apl.registry import PluginError
from apl.structs import GroundAtom, Predicate, State


@runtime_checkable
class QueryPolicy(Protocol):
    """Picks the atoms of ``state`` to ask the expert about, from ``atoms`` (every ground
    atom of the state), given the current classifiers; every random draw from ``rng``."""

    def __call__(
        self,
        state: State,
        atoms: Sequence[GroundAtom],
        interpretation: LearnedInterpretation,
        rng: np.random.Generator,
    ) -> list[GroundAtom]: ...


@dataclass(frozen=True)
class QueryContext:
    """What a query policy plugin is built from: the run's config, whose settings
    (``alpha``, ``query_p``) the built-in policies take, and what the run's
    classifier plugin (``classifier``, its name) gives: ``members`` says whether it has
    ``member_proba``, the per-member probabilities a disagreement score needs (without
    it, ``member_proba`` answers as one member, which never disagrees)."""

    config: LearnConfig
    classifier: str
    members: bool


class QueryPolicyFactory(Protocol):
    """A registered query policy: a class or function called with the run's context (and
    the options of the config's ``query_policy_options`` table, for one that takes any)."""

    def __call__(self, *, context: QueryContext) -> QueryPolicy: ...


class EntropyQuery:
    """Ask about every atom whose entropy exceeds ``alpha``."""

    def __init__(self, alpha: float = 0.05) -> None:
        self.alpha = check_alpha(alpha)

    def score(
        self, state: State, atoms: Sequence[GroundAtom], interpretation: LearnedInterpretation
    ) -> FloatArray:
        """Each atom's uncertainty in nats, compared with ``alpha``: here its entropy."""
        return interpretation.entropy(state, atoms)

    def __call__(
        self,
        state: State,
        atoms: Sequence[GroundAtom],
        interpretation: LearnedInterpretation,
        rng: np.random.Generator,
    ) -> list[GroundAtom]:
        if not atoms:
            return []
        score = self.score(state, atoms, interpretation)
        return [a for a, h in zip(atoms, score, strict=True) if h > self.alpha]


def mutual_information(
    state: State, atoms: Sequence[GroundAtom], interpretation: LearnedInterpretation
) -> FloatArray:
    """BALD's score of each atom in nats: H(mean of the members' P(true)) less the mean of
    the members' H(P(true)). It lies in [0, ln 2] and is at most the atom's entropy; it is
    0 where every member says the same, however unsure each one is."""
    out = np.zeros(len(atoms))
    positions: dict[Predicate, list[int]] = {}
    for i, atom in enumerate(atoms):
        positions.setdefault(atom.predicate, []).append(i)
    for predicate, index in positions.items():
        groundings = [atoms[i].objects for i in index]
        members = interpretation[predicate].member_proba(state, groundings)  # (k, n)
        mean_entropy = binary_entropy(members).mean(axis=0)
        out[index] = np.maximum(binary_entropy(members.mean(axis=0)) - mean_entropy, 0.0)
    return out


class BaldQuery(EntropyQuery):
    """Ask about every atom whose BALD score (:func:`mutual_information`) exceeds ``alpha``."""

    def score(
        self, state: State, atoms: Sequence[GroundAtom], interpretation: LearnedInterpretation
    ) -> FloatArray:
        return mutual_information(state, atoms, interpretation)


class AskAll:
    def __call__(
        self,
        state: State,
        atoms: Sequence[GroundAtom],
        interpretation: LearnedInterpretation,
        rng: np.random.Generator,
    ) -> list[GroundAtom]:
        return list(atoms)


class AskNone:
    def __call__(
        self,
        state: State,
        atoms: Sequence[GroundAtom],
        interpretation: LearnedInterpretation,
        rng: np.random.Generator,
    ) -> list[GroundAtom]:
        return []


class AskRandomly:
    """Ask about each atom independently with probability ``p``."""

    def __init__(self, p: float = 0.03) -> None:
        self.p = check_probability("random_query_p", p)

    def __call__(
        self,
        state: State,
        atoms: Sequence[GroundAtom],
        interpretation: LearnedInterpretation,
        rng: np.random.Generator,
    ) -> list[GroundAtom]:
        draws = rng.uniform(size=len(atoms))
        return [a for a, u in zip(atoms, draws, strict=True) if u < self.p]


def entropy(*, context: QueryContext, alpha: float | None = None) -> EntropyQuery:
    """The paper's policy at ``alpha``, by default the config's."""
    return EntropyQuery(context.config.alpha if alpha is None else alpha)


def bald(*, context: QueryContext, alpha: float | None = None) -> BaldQuery:
    """BALD at ``alpha``, by default the config's; refused for a classifier without
    members, with which the score would be 0 everywhere and nothing would ever be asked."""
    if not context.members:
        raise PluginError(
            "query policy 'bald' needs a classifier with ensemble members (member_proba); "
            f"classifier {context.classifier!r} has none: use --classifier ensemble, or "
            "another query policy"
        )
    return BaldQuery(context.config.alpha if alpha is None else alpha)


def ask_all(*, context: QueryContext) -> AskAll:
    return AskAll()


def ask_none(*, context: QueryContext) -> AskNone:
    return AskNone()


def ask_randomly(*, context: QueryContext, p: float | None = None) -> AskRandomly:
    """Ask Randomly at the rate ``p``, by default the config's
    (:attr:`~apl.config.LearnConfig.query_p`)."""
    return AskRandomly(context.config.query_p if p is None else check_probability("p", p))
