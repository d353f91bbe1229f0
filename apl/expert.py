"""The expert: the only way the learner learns what a predicate means.

The learner hands the expert a state and a query (a set of ground atoms) and gets back a
label for each atom it answered. :class:`OracleExpert` answers with the domain's scripted
interpretations, each answer flipped with probability ``label_noise``; a person at the
terminal answers through :class:`apl.human.HumanExpert`. Both meet the :class:`Expert`
contract, and the learning loop only ever holds an ``Expert``, never an interpretation.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np

from apl.abstraction import Interpretation, groundings
from apl.config import check_probability
from apl.structs import GroundAtom, Object, Predicate, State


class Expert(Protocol):
    """Answers queries. An atom left out of the answer was skipped (a person may skip)."""

    def answer(
        self, state: State, query: Sequence[GroundAtom]
    ) -> list[tuple[GroundAtom, bool]]: ...


class OracleExpert:
    """Answers with scripted interpretations, optionally flipping each answer."""

    def __init__(
        self, interpretation: Interpretation, label_noise: float = 0.0, seed: int = 0
    ) -> None:
        self._interpretation = interpretation
        self._label_noise = check_probability("label_noise", label_noise)
        self._rng = np.random.default_rng([seed, 7])

    def answer(self, state: State, query: Sequence[GroundAtom]) -> list[tuple[GroundAtom, bool]]:
        by_pred: dict[Predicate, list[tuple[Object, ...]]] = {}
        for atom in query:
            by_pred.setdefault(atom.predicate, []).append(atom.objects)
        truth: dict[GroundAtom, bool] = {}
        for pred, combos in by_pred.items():
            labels = self._interpretation[pred](state, combos)
            truth.update(
                {GroundAtom(pred, g): bool(v) for g, v in zip(combos, labels, strict=True)}
            )
        answers = []
        for atom in query:
            label = truth[atom]
            if self._label_noise > 0 and self._rng.uniform() < self._label_noise:
                label = not label
            answers.append((atom, label))
        return answers

    def rng_state(self) -> dict[str, Any]:
        return dict(self._rng.bit_generator.state)

    def set_rng_state(self, state: dict[str, Any]) -> None:
        self._rng.bit_generator.state = state


def initial_examples(
    interpretation: Interpretation,
    predicates: Sequence[Predicate],
    states: Sequence[State],
    rng: np.random.Generator,
) -> list[tuple[State, GroundAtom, bool]]:
    """One positive and one negative example per predicate, drawn at random (the paper's
    initial dataset) from every ground atom of ``states``, which are the demonstrations'."""
    examples: list[tuple[State, GroundAtom, bool]] = []
    for pred in predicates:
        pools: dict[bool, list[tuple[State, GroundAtom]]] = {True: [], False: []}
        for state in states:
            combos = groundings(pred, state.objects)
            if combos:
                for combo, label in zip(combos, interpretation[pred](state, combos), strict=True):
                    pools[bool(label)].append((state, GroundAtom(pred, combo)))
        for wanted in (True, False):
            if not pools[wanted]:
                raise ValueError(
                    f"no demonstration state has a {'true' if wanted else 'false'} atom of "
                    f"{pred.name}, so the expert cannot give its initial example"
                )
            state, atom = pools[wanted][int(rng.integers(len(pools[wanted])))]
            examples.append((state, atom, wanted))
    return examples
