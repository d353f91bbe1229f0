"""Distinct parameters, distinct objects: apl's grounding rule, written into the planner's task.

apl grounds an operator with distinct objects only (:func:`apl.operators.typed_tuples`):
its controllers act on one block at a time, and a learned operator such as
``Stack2(?robot, ?block0, ?block1, ?block2)`` describes three different blocks. PDDL lets
a planner bind one object to two parameters of the same type, so the planner searched a
larger task than apl's, and returned sketches apl could only throw away: early in a
Blocks run the learned operators of three block parameters ground to 216 actions each
instead of 120, and most of SymK's sketches bind one block twice
(docs/notes/2026-12-17-performance-s06-distinct-objects.md).

The rule stays within ``:strips :typing``, so every planner reads it: one static
predicate per type, ``apl_distinct_<type>``, true of every ordered pair of two different
objects of that type, is added to the preconditions of each operator for each pair of
its parameters of that type. Planners drop ground actions whose static preconditions are
false while grounding, so the task they search is apl's. The compiled operators keep
their names, so their plans need no translation back. The learned domain that users read
(``learned/domain.pddl``) is the uncompiled one.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace

from apl.operators import Operator
from apl.structs import GroundAtom, LiftedAtom, Object, Predicate, Type

PREFIX = "apl_distinct_"


@dataclass(frozen=True)
class DistinctParameters:
    """The operators with their distinctness preconditions, and the static predicates."""

    operators: tuple[Operator, ...]
    predicates: tuple[Predicate, ...]

    def init(self, objects: Sequence[Object]) -> frozenset[GroundAtom]:
        """The static atoms of a task: each predicate on every ordered pair of its type."""
        atoms: set[GroundAtom] = set()
        for pred in self.predicates:
            of_type = [o for o in objects if o.type == pred.types[0]]
            atoms.update(pred(a, b) for a, b in itertools.permutations(of_type, 2))
        return frozenset(atoms)


def distinct_parameters(operators: Sequence[Operator]) -> DistinctParameters:
    """Compile apl's rule that distinct parameters take distinct objects (module docstring)."""
    predicates: dict[Type, Predicate] = {}
    compiled = []
    for op in operators:
        extra: set[LiftedAtom] = set()
        for a, b in itertools.combinations(op.parameters, 2):
            if a.type == b.type:
                if a.type not in predicates:
                    predicates[a.type] = Predicate(PREFIX + a.type.name, (a.type, a.type))
                extra.add(predicates[a.type].lifted(a, b))
        compiled.append(replace(op, preconditions=op.preconditions | extra) if extra else op)
    ordered = tuple(sorted(predicates.values(), key=lambda p: p.name))
    return DistinctParameters(tuple(compiled), ordered)
