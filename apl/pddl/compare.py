"""Learned operators against a domain's reference operators: which equals which, and how
the others differ.

Each learned operator is paired with at most one reference operator of the same
controller, and each reference operator with at most one learned one, so that the pairs
differ in as few atoms and parameters as can be (an assignment solved by SciPy's
``linear_sum_assignment``). Within a pair the learned operator's parameters are renamed
to the reference operator's: the controller's arguments position by position, the others
by type, in whichever way leaves the fewest differences. A pair with none is the same
operator up to renaming, as :func:`apl.learning.operator_learning.equal_up_to_renaming`
counts it. A learned operator left unpaired (a domain can teach more operators than its
reference has, Place on a target and Place elsewhere) is shown against the reference
operator of its controller nearest to it; a reference operator left unpaired has no
learned counterpart.

Differences are said in the reference operator's names: a *missing* precondition or
effect is the reference's and not the learned operator's, an *extra* one the learned
operator's and not the reference's; a learned parameter with no counterpart keeps its
own name.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from apl.operators import Operator
from apl.pddl.writer import pddl_name
from apl.structs import LiftedAtom, Variable

#: an operator's atoms, by the attribute that holds them and the name a difference uses
PARTS = (
    ("preconditions", "precondition"),
    ("add_effects", "add effect"),
    ("delete_effects", "delete effect"),
)


@dataclass(frozen=True)
class Pairing:
    """A learned operator against a reference operator of the same controller."""

    learned: Operator
    reference: Operator
    #: learned parameter -> reference parameter, for those that have a counterpart
    renaming: Mapping[Variable, Variable]
    #: the learned parameters without a counterpart, and the reference's
    extra_parameters: tuple[Variable, ...]
    missing_parameters: tuple[Variable, ...]
    #: part name (``precondition``, ...) -> the reference's atoms the learned operator
    #: lacks, and the learned operator's (renamed) atoms the reference lacks
    missing: Mapping[str, frozenset[LiftedAtom]]
    extra: Mapping[str, frozenset[LiftedAtom]]

    @property
    def differences(self) -> int:
        """How many parameters and atoms differ."""
        atoms = sum(len(a) for a in (*self.missing.values(), *self.extra.values()))
        return atoms + len(self.extra_parameters) + len(self.missing_parameters)

    @property
    def equal(self) -> bool:
        """The same operator up to renaming."""
        return self.differences == 0

    def describe(self) -> list[str]:
        """One line per difference, in the reference operator's names."""
        lines = [f"extra parameter {v.name} - {v.type.name}" for v in self.extra_parameters]
        lines += [f"missing parameter {v.name} - {v.type.name}" for v in self.missing_parameters]
        for _, part in PARTS:
            lines += [f"missing {part} {pddl_atom(a)}" for a in sorted(self.missing[part])]
            lines += [f"extra {part} {pddl_atom(a)}" for a in sorted(self.extra[part])]
        return lines


@dataclass(frozen=True)
class Comparison:
    """Every learned operator against the reference operators."""

    #: learned operators paired with a reference operator, in the learned order
    paired: tuple[Pairing, ...]
    #: learned operators left unpaired, each against its nearest reference operator of
    #: its controller (None: the reference has no operator of that controller)
    unpaired: tuple[tuple[Operator, Pairing | None], ...]
    #: reference operators no learned operator is paired with
    unmatched: tuple[Operator, ...]

    @property
    def equal(self) -> bool:
        """Whether the two sets are the same up to renaming."""
        return not self.unpaired and not self.unmatched and all(p.equal for p in self.paired)

    def describe(self) -> list[str]:
        """What a person reads: a line per learned operator and per difference, a line per
        reference operator without a counterpart, and a count."""
        lines: list[str] = []
        for p in self.paired:
            verdict = "equals" if p.equal else "differs from"
            lines.append(f"{p.learned.name} {verdict} {p.reference.name}{_renamed(p)}")
            lines += [f"  {line}" for line in p.describe()]
        for op, near in self.unpaired:
            if near is None:
                lines.append(f"{op.name}: no reference operator drives {op.controller.name}")
                continue
            lines.append(
                f"{op.name}: no counterpart; nearest is {near.reference.name}{_renamed(near)}"
            )
            lines += [f"  {line}" for line in near.describe()]
        lines += [f"{op.name} (reference): no learned counterpart" for op in self.unmatched]
        same = sum(p.equal for p in self.paired)
        total = len(self.paired) + len(self.unpaired)
        lines.append(
            f"{same} of {total} learned operators equal a reference operator up to renaming; "
            f"{len(self.unmatched)} of {len(self.paired) + len(self.unmatched)} reference "
            "operators have no learned counterpart"
        )
        return lines


def compare(learned: Sequence[Operator], reference: Sequence[Operator]) -> Comparison:
    """Pair ``learned`` with ``reference`` one to one, fewest differences first (see the
    module's docstring)."""
    best = [[pair(op, ref) for ref in reference] for op in learned]
    # an impossible pair (another controller) costs more than every possible pair together
    impossible = 1 + sum(p.differences for row in best for p in row if p is not None)
    cost = np.array(
        [[impossible if p is None else p.differences for p in row] for row in best], dtype=float
    ).reshape(len(learned), len(reference))
    rows, cols = linear_sum_assignment(cost)
    chosen = {int(i): int(j) for i, j in zip(rows, cols, strict=True) if best[i][j] is not None}
    paired = tuple(_known(best[i][j]) for i, j in sorted(chosen.items()))
    unpaired = tuple(
        (op, min((p for p in best[i] if p is not None), key=lambda p: p.differences, default=None))
        for i, op in enumerate(learned)
        if i not in chosen
    )
    taken = set(chosen.values())
    unmatched = tuple(ref for j, ref in enumerate(reference) if j not in taken)
    return Comparison(paired, unpaired, unmatched)


def pair(learned: Operator, reference: Operator) -> Pairing | None:
    """``learned`` against ``reference`` under the renaming that leaves the fewest
    differences; None when they drive different controllers."""
    if learned.controller != reference.controller:
        return None
    pairings = (_pairing(learned, reference, sub) for sub in _renamings(learned, reference))
    return min(pairings, key=lambda p: p.differences, default=None)


def pddl_atom(atom: LiftedAtom) -> str:
    """``(Holding ?robot ?block)``: a lifted atom as the PDDL domain file writes it."""
    return "(" + " ".join([pddl_name(atom.predicate.name), *(v.name for v in atom.variables)]) + ")"


def _known(pairing: Pairing | None) -> Pairing:
    assert pairing is not None  # the assignment keeps possible pairs only
    return pairing


def _renamed(p: Pairing) -> str:
    """`` (?block0 as ?block, ...)``: the renaming in the reference's parameter order,
    where any name changes."""
    back = {b: a for a, b in p.renaming.items()}
    moved = [f"{back[b].name} as {b.name}" for b in p.reference.parameters
             if b in back and back[b].name != b.name]  # fmt: skip
    return f" ({', '.join(moved)})" if moved else ""


def _renamings(learned: Operator, reference: Operator) -> Iterator[dict[Variable, Variable]]:
    """Every type-preserving one-to-one map from some of ``learned``'s parameters to
    ``reference``'s that sends controller arguments to controller arguments position by
    position and pairs as many of the other parameters as their types allow."""
    fixed = dict(zip(learned.controller_args, reference.controller_args, strict=True))
    if len(set(fixed.values())) != len(fixed):
        return
    free_l = [v for v in learned.parameters if v not in fixed]
    free_r = [v for v in reference.parameters if v not in fixed.values()]
    types = sorted({v.type.name for v in (*free_l, *free_r)})
    choices = []
    for t in types:
        mine = [v for v in free_l if v.type.name == t]
        theirs = [v for v in free_r if v.type.name == t]
        k = min(len(mine), len(theirs))
        choices.append(
            [
                list(zip(a, b, strict=True))
                for a in itertools.permutations(mine, k)
                for b in itertools.combinations(theirs, k)
            ]
        )
    for picks in itertools.product(*choices):
        yield {**fixed, **{a: b for chosen in picks for a, b in chosen}}


def _pairing(learned: Operator, reference: Operator, sub: Mapping[Variable, Variable]) -> Pairing:
    """The differences of ``learned`` renamed by ``sub`` from ``reference``; a learned
    parameter outside ``sub`` keeps its name (with ``_learned`` appended where the
    reference has a parameter of that name)."""
    names = {v.name for v in reference.parameters}
    full = dict(sub)
    for v in learned.parameters:
        if v not in full:
            name = v.name
            while name in names:
                name += "_learned"
            full[v] = Variable(name, v.type)

    def renamed(atoms: frozenset[LiftedAtom]) -> frozenset[LiftedAtom]:
        return frozenset(
            LiftedAtom(a.predicate, tuple(full[v] for v in a.variables)) for a in atoms
        )

    missing, extra = {}, {}
    for attr, part in PARTS:
        mine, theirs = renamed(getattr(learned, attr)), getattr(reference, attr)
        missing[part], extra[part] = theirs - mine, mine - theirs
    return Pairing(
        learned,
        reference,
        dict(sub),
        tuple(full[v] for v in learned.parameters if v not in sub),
        tuple(v for v in reference.parameters if v not in sub.values()),
        missing,
        extra,
    )
