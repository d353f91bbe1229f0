"""What the learner produces: the learned predicates' interpretation and the operators.

It lives with the learning code, not with the explorers that read it: the learner makes
it after every retraining, and the explorers, the query policies, the snapshots and the
planner only read it. It is frozen, so a reader cannot change what the learner believes;
code that plans with other operators (``apl plan --domain-file``) makes a copy with
:func:`dataclasses.replace`.
"""

from __future__ import annotations

from dataclasses import dataclass

from apl.learning.dataset import AtomDataset
from apl.learning.interpretation import LearnedInterpretation
from apl.operators import Operator
from apl.structs import Predicate


@dataclass(frozen=True)
class Models:
    """What the learner currently believes: its predicates' classifiers and its operators,
    with the labelled atoms they were trained on."""

    predicates: tuple[Predicate, ...]
    interpretation: LearnedInterpretation
    operators: tuple[Operator, ...]
    dataset: AtomDataset
