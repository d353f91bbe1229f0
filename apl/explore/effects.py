"""Effect checks (beyond the paper): ask the expert about what learned operators change.

An operator is learned from the transitions whose abstract effects agree, so one atom that
the classifiers misjudge in the same way across a few per cent of the data forms an
operator of its own, with a spurious extra effect, which the planner then prefers because
it achieves more (docs/results.md, "Spurious operators in Blocks"). The paper's query
policy cannot see such an error: it asks where the ensemble is unsure, and these atoms are
misjudged with confidence. A count or share rule on the partitions cannot tell such a
cluster from a rare right operator either
(docs/notes/2026-12-22-performance-s21-spurious-operators.md).

An effect check asks instead about the atoms an operator claims to change. After an
episode's retraining, for each learned operator and each of its first ``per_operator`` transitions
(in the order they were collected), the expert is asked about every ground add and delete
effect, in the state before and in the state after the transition, unless it has already
answered that atom in that state. A right operator's transitions are confirmed once and
never asked about again; a spurious one's labels contradict the classifier, and once the
classifier is refitted its transitions leave the cluster, and the next ones to lead it are
asked about in turn, until the cluster falls below ``min_operator_data`` or is right.

The expert answers about stored states of earlier steps, not only the current one: in
simulation it always can; a robot would show the person a logged observation.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from apl.learning.dataset import LabelledAtom
from apl.learning.operator_learning import Partition
from apl.structs import GroundAtom, State


def effect_queries(
    partitions: Sequence[Partition],
    answered: Iterable[LabelledAtom],
    per_operator: int,
) -> list[tuple[State, list[GroundAtom]]]:
    """The queries of one round of effect checks, grouped by state in a fixed order (the
    partitions', then their transitions', then the effects' sorted order), each state at
    most once; ``answered`` are the labels the expert has given (one per state and atom
    is enough: a state is known by identity, as the run's data and checkpoint keep it)."""
    done = {(id(ex.state), ex.atom) for ex in answered}
    asked: dict[int, tuple[State, list[GroundAtom]]] = {}
    for partition in partitions:
        for segment in partition.segments[:per_operator]:
            ground = partition.operator.ground(segment.objects)
            changed = sorted(ground.add_effects | ground.delete_effects)
            for state in (segment.transition.state, segment.transition.next_state):
                for atom in changed:
                    if (id(state), atom) not in done:
                        done.add((id(state), atom))
                        asked.setdefault(id(state), (state, []))[1].append(atom)
    return list(asked.values())
