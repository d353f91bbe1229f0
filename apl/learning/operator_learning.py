"""Operator learning by clustering transitions and intersecting preconditions (paper §3.2).

Every transition (s, a, s') is abstracted under an interpretation into (S, a, S'); its
effects are S' - S (add) and S - S' (delete). Transitions are partitioned so that two share
a partition when their controllers are the same and some object substitution maps one's
controller arguments and effects onto the other's. Each partition becomes an operator:

* parameters: the controller's object arguments (in the controller's order) and every
  object that appears in an effect (after them, by type name then object name in the
  partition's first transition); variables are named ``?<type><i>``;
* effects: the partition's lifted effects;
* preconditions: the lifted atoms common to the initial abstract states of all its
  transitions, each lifted by its own substitution.

Objects outside the parameters are not lifted: an initial atom that mentions one (for
instance ``Covers(b, t)`` for a target that a Pick does not touch) is left out of the
intersection. Making such objects extra parameters would multiply an operator's groundings
by objects it never acts on, for preconditions that hold only by coincidence of the data;
none of the paper's domains needs them.

Transitions that change nothing in the abstract state teach no operator and are skipped
(otherwise every failed action would form a no-op operator). Partitions with fewer than
``min_data`` transitions are dropped, as in the paper; with ``min_share`` > 0, so are those
holding less than that share of the transitions that changed the abstract state (the
authors' code has the same rule, in percent, off by default). A misclassified atom that
recurs in a few per cent of the data forms an effect cluster of its own, an operator
with a spurious extra effect that the planner then prefers because it achieves more
(docs/results.md, "Spurious operators in Blocks"); a share rule drops it where an absolute
count cannot, since the count of such transitions grows with the data, but not one that
recurs above the share (one Blocks seed of three was held back by such a cluster, so the
rule is an option, not a fix). Operators are named
``<Controller><i>``, numbered per controller in the order their partitions first appear in
the data: the data only grow between retrainings, so names stay as stable as they can.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Hashable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar

from apl.abstraction import Interpretation, abstract_all
from apl.learning.cache import AbstractionCache
from apl.learning.dataset import Transition
from apl.operators import Operator
from apl.structs import Controller, GroundAtom, LiftedAtom, Object, Predicate, Type, Variable


@dataclass(frozen=True)
class Segment:
    """A transition of a partition with the objects bound to the operator's parameters."""

    transition: Transition
    #: the operator's arguments in parameter order (the sampler's input objects)
    objects: tuple[Object, ...]


@dataclass(frozen=True)
class Partition:
    """A learned operator (without sampler) and the transitions it was learned from."""

    operator: Operator
    segments: tuple[Segment, ...]


class _Typed(Hashable, Protocol):
    @property
    def type(self) -> Type: ...


S = TypeVar("S", bound=_Typed)
D = TypeVar("D", bound=_Typed)

#: a group's index, a transition's controller and arguments, its add and delete effects
_UnifyKey = tuple[
    int, tuple[Controller, tuple[Object, ...]], frozenset[GroundAtom], frozenset[GroundAtom]
]


def _bijections(src: Sequence[S], dst: Sequence[D], fixed: Mapping[S, D]) -> Iterator[dict[S, D]]:
    """Every type-preserving bijection src -> dst that extends ``fixed``, in a fixed order."""
    if len(src) != len(dst) or len(set(fixed.values())) != len(fixed):
        return
    if any(s.type != d.type for s, d in fixed.items()):
        return
    taken = set(fixed.values())
    free_src = [s for s in src if s not in fixed]
    free_dst = [d for d in dst if d not in taken]
    types = sorted({s.type.name for s in free_src} | {d.type.name for d in free_dst})
    src_by = [[s for s in free_src if s.type.name == t] for t in types]
    dst_by = [[d for d in free_dst if d.type.name == t] for t in types]
    if any(len(a) != len(b) for a, b in zip(src_by, dst_by, strict=True)):
        return
    for perms in itertools.product(*(itertools.permutations(b) for b in dst_by)):
        sub = dict(fixed)
        for sources, targets in zip(src_by, perms, strict=True):
            sub.update(zip(sources, targets, strict=True))
        yield sub


def _lift(atoms: frozenset[GroundAtom], sub: Mapping[Object, Variable]) -> frozenset[LiftedAtom]:
    """The atoms whose objects are all in ``sub``, with objects replaced by variables."""
    return frozenset(
        LiftedAtom(a.predicate, tuple(sub[o] for o in a.objects))
        for a in atoms
        if all(o in sub for o in a.objects)
    )


@dataclass
class _Group:
    """A partition under construction: its lifted signature and its members so far."""

    controller: Controller
    parameters: tuple[Variable, ...]
    controller_args: tuple[Variable, ...]
    add: frozenset[LiftedAtom]
    delete: frozenset[LiftedAtom]
    shape: Counter[tuple[str, str]]
    members: list[tuple[Transition, frozenset[GroundAtom], dict[Object, Variable]]]

    @staticmethod
    def start(
        t: Transition,
        before: frozenset[GroundAtom],
        add: frozenset[GroundAtom],
        delete: frozenset[GroundAtom],
    ) -> _Group:
        ctrl_objs = list(dict.fromkeys(t.action.objects))
        effect_objs = {o for a in add | delete for o in a.objects} - set(ctrl_objs)
        ordered = ctrl_objs + sorted(effect_objs, key=lambda o: (o.type.name, o.name))
        counts: Counter[str] = Counter()
        sub: dict[Object, Variable] = {}
        for obj in ordered:
            sub[obj] = Variable(f"?{obj.type.name}{counts[obj.type.name]}", obj.type)
            counts[obj.type.name] += 1
        return _Group(
            controller=t.action.controller,
            parameters=tuple(sub[o] for o in ordered),
            controller_args=tuple(sub[o] for o in t.action.objects),
            add=_lift(add, sub),
            delete=_lift(delete, sub),
            shape=_shape(add, delete),
            members=[(t, before, sub)],
        )

    def unify(
        self, t: Transition, add: frozenset[GroundAtom], delete: frozenset[GroundAtom]
    ) -> dict[Object, Variable] | None:
        """A substitution mapping ``t``'s controller arguments and effects onto this group's."""
        if t.action.controller != self.controller or _shape(add, delete) != self.shape:
            return None
        effect_objs = (o for a in add | delete for o in a.objects)
        objs = list(dict.fromkeys([*t.action.objects, *effect_objs]))
        fixed: dict[Object, Variable] = {}
        for obj, var in zip(t.action.objects, self.controller_args, strict=True):
            if fixed.setdefault(obj, var) != var:
                return None
        for sub in _bijections(sorted(objs), self.parameters, fixed):
            if _lift(add, sub) == self.add and _lift(delete, sub) == self.delete:
                return sub
        return None

    def partition(self, name: str) -> Partition:
        pre = frozenset.intersection(*(_lift(before, sub) for _, before, sub in self.members))
        operator = Operator(
            name, self.parameters, pre, self.add, self.delete, self.controller, self.controller_args
        )
        segments = []
        for t, _, sub in self.members:
            inverse = {v: o for o, v in sub.items()}
            segments.append(Segment(t, tuple(inverse[v] for v in self.parameters)))
        return Partition(operator, tuple(segments))


def _shape(add: frozenset[GroundAtom], delete: frozenset[GroundAtom]) -> Counter[tuple[str, str]]:
    """A cheap invariant of effects under substitution, to skip hopeless unifications."""
    adds = [("add", a.predicate.name) for a in add]
    return Counter(adds + [("del", a.predicate.name) for a in delete])


def learn_operators(
    transitions: Sequence[Transition],
    predicates: Sequence[Predicate],
    interpretation: Interpretation,
    min_data: int = 10,
    abstractions: AbstractionCache | None = None,
    min_share: float = 0.0,
) -> list[Partition]:
    """Operators learned from ``transitions`` under ``interpretation``, with their data.

    The result is ordered by controller name, then by first appearance; the same data and
    interpretation always give the same operators, names and order. ``abstractions``, kept
    by the caller across retrainings, spares abstracting again the states whose
    predicates' models did not change; the result is the same with or without it.
    """
    groups: list[_Group] = []
    # an episode's next state is its next transition's state: abstract each state once
    states = {id(s): s for t in transitions for s in (t.state, t.next_state)}
    abstract = abstract_all if abstractions is None else abstractions.abstract_all
    atoms = abstract(list(states.values()), predicates, interpretation)
    abstracted = dict(zip(states, atoms, strict=True))
    # whether a transition joins a group depends only on its controller, arguments and
    # effects, and a run repeats few of those over many transitions
    unified: dict[_UnifyKey, dict[Object, Variable] | None] = {}
    for t in transitions:
        before, after = abstracted[id(t.state)], abstracted[id(t.next_state)]
        add, delete = after - before, before - after
        if not add and not delete:
            continue
        signature = (t.action.controller, t.action.objects)
        for i, group in enumerate(groups):
            key = (i, signature, add, delete)
            if key not in unified:
                unified[key] = group.unify(t, add, delete)
            sub = unified[key]
            if sub is not None:
                group.members.append((t, before, sub))
                break
        else:
            groups.append(_Group.start(t, before, add, delete))
    changed = sum(len(g.members) for g in groups)
    least = max(min_data, min_share * changed)
    kept = [g for g in groups if len(g.members) >= least]
    kept.sort(key=lambda g: g.controller.name)
    counts: Counter[str] = Counter()
    partitions = []
    for group in kept:
        name = f"{group.controller.name}{counts[group.controller.name]}"
        counts[group.controller.name] += 1
        partitions.append(group.partition(name))
    return partitions


def _rename(
    atoms: frozenset[LiftedAtom], sub: Mapping[Variable, Variable]
) -> frozenset[LiftedAtom]:
    return frozenset(LiftedAtom(x.predicate, tuple(sub[v] for v in x.variables)) for x in atoms)


def _same_up_to_renaming(a: Operator, b: Operator) -> bool:
    if a.controller != b.controller or len(a.parameters) != len(b.parameters):
        return False
    fixed: dict[Variable, Variable] = {}
    for va, vb in zip(a.controller_args, b.controller_args, strict=True):
        if fixed.setdefault(va, vb) != vb:
            return False

    return any(
        _rename(a.preconditions, sub) == b.preconditions
        and _rename(a.add_effects, sub) == b.add_effects
        and _rename(a.delete_effects, sub) == b.delete_effects
        for sub in _bijections(a.parameters, b.parameters, fixed)
    )


def equal_up_to_renaming(ops_a: Sequence[Operator], ops_b: Sequence[Operator]) -> bool:
    """True when the two operator sets differ only in operator and variable names.

    Parameter order is a naming choice too: variables may be permuted (keeping types), but
    controller arguments must correspond position by position. Samplers are ignored.
    """
    if len(ops_a) != len(ops_b):
        return False
    unmatched = list(ops_b)
    for op in ops_a:
        match = next((other for other in unmatched if _same_up_to_renaming(op, other)), None)
        if match is None:
            return False
        unmatched.remove(match)
    return True
