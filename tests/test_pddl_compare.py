"""``apl pddl-compare`` and :mod:`apl.pddl.compare`: learned operators read against the
domain's reference operators, each paired with the one it equals up to renaming, and
every difference named (a missing precondition of a hand-edited file, an extra effect,
an operator with no counterpart)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from reliability_support import apl_here, learn_in_process, one_line_error

from apl.domains.blocks import Blocks
from apl.domains.pickplace1d import PickPlace1D
from apl.learning.operator_learning import equal_up_to_renaming
from apl.operators import Operator
from apl.pddl.compare import compare, pair
from apl.pddl.reader import read_domain_file
from apl.pddl.writer import domain_pddl
from apl.structs import LiftedAtom, Variable


def renamed(op: Operator, name: str) -> Operator:
    """``op`` under another name, its parameters renamed ``?p0``, ``?p1``, ... and listed
    in reverse order: what a learner may write for the same operator."""
    sub = {v: Variable(f"?p{i}", v.type) for i, v in enumerate(op.parameters)}

    def atoms(xs: frozenset[LiftedAtom]) -> frozenset[LiftedAtom]:
        return frozenset(LiftedAtom(a.predicate, tuple(sub[v] for v in a.variables)) for a in xs)

    return Operator(name, tuple(sub[v] for v in reversed(op.parameters)),
                    atoms(op.preconditions), atoms(op.add_effects), atoms(op.delete_effects),
                    op.controller, tuple(sub[v] for v in op.controller_args))  # fmt: skip


def by_name(ops: list[Operator]) -> dict[str, Operator]:
    return {op.name: op for op in ops}


def test_renamed_operators_equal_their_reference_ones(domain: PickPlace1D) -> None:
    reference = domain.reference_operators()
    for ref in [*reference, *Blocks().reference_operators()]:
        found = pair(renamed(ref, "Learned0"), ref)
        assert found is not None and found.equal, ref.name
    learned = [renamed(op, f"PickPlace{i}") for i, op in enumerate(reversed(reference))]
    comparison = compare(learned, reference)
    assert comparison.equal and equal_up_to_renaming(learned, reference)
    assert [(p.learned.name, p.reference.name) for p in comparison.paired] == [
        ("PickPlace0", "Place"),
        ("PickPlace1", "Pick"),
    ]
    assert (
        comparison.describe()[0]
        == "PickPlace0 equals Place (?p0 as ?robot, ?p1 as ?block, ?p2 as ?target)"
    )


def test_stack_is_matched_with_its_controller_arguments_in_place() -> None:
    """Blocks' Stack has two blocks: the controller's order says which is which, so the
    operator with the two swapped differs."""
    stack = by_name(Blocks().reference_operators())["Stack"]
    robot, block, other = stack.parameters
    swap = {robot: robot, block: other, other: block}
    swapped = dataclasses.replace(
        stack, controller_args=tuple(swap[v] for v in stack.controller_args)
    )
    found = pair(swapped, stack)
    assert found is not None and not found.equal
    assert pair(stack, stack) is not None and equal_up_to_renaming([stack], [stack])
    assert not equal_up_to_renaming([swapped], [stack])


def test_every_difference_is_named(domain: PickPlace1D) -> None:
    """A Place that lost its precondition, a Pick with an extra effect, and an exact Place:
    the exact one takes Place, so the first is left over, shown against Place."""
    pick, place = domain.reference_operators()
    hand_empty = next(iter(pick.preconditions))
    learned = [
        dataclasses.replace(place, name="A", preconditions=frozenset()),
        dataclasses.replace(pick, name="B", add_effects=pick.add_effects | {hand_empty}),
        dataclasses.replace(place, name="C"),
    ]
    comparison = compare(learned, [pick, place])
    assert comparison.describe() == [
        "B differs from Pick",
        "  extra add effect (HandEmpty ?robot)",
        "C equals Place",
        "A: no counterpart; nearest is Place",
        "  missing precondition (Holding ?robot ?block)",
        "1 of 3 learned operators equal a reference operator up to renaming; 0 of 2 reference "
        "operators have no learned counterpart",
    ]
    assert not comparison.equal


def test_an_operator_of_no_learned_counterpart_and_one_with_an_extra_parameter(
    domain: PickPlace1D,
) -> None:
    pick, place = domain.reference_operators()
    target = place.parameters[2]
    wide = dataclasses.replace(pick, name="PickFromTarget", parameters=(*pick.parameters, target))
    comparison = compare([wide], [pick, place])
    assert comparison.describe() == [
        "PickFromTarget differs from Pick",
        "  extra parameter ?target - target",
        "Place (reference): no learned counterpart",
        "0 of 1 learned operators equal a reference operator up to renaming; 1 of 2 reference "
        "operators have no learned counterpart",
    ]


def test_a_hand_edited_domain_without_a_precondition_is_reported(
    domain: PickPlace1D, tmp_path: Path
) -> None:
    text = domain_pddl(domain.name, domain.types, domain.predicates, domain.reference_operators())
    edited = tmp_path / "edited.pddl"
    edited.write_text(
        text.replace(":precondition (and (Holding ?robot ?block))", ":precondition (and)")
    )
    assert edited.read_text() != text
    done = apl_here("pddl-compare", "--file", edited, "--domain", "pickplace1d")
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [
        f"{edited} against the reference operators of pickplace1d:",
        "Pick equals Pick",
        "Place differs from Place",
        "  missing precondition (Holding ?robot ?block)",
        "1 of 2 learned operators equal a reference operator up to renaming; 0 of 2 reference "
        "operators have no learned counterpart",
    ]


def test_a_learned_run_is_compared_with_the_reference(domain: PickPlace1D, tmp_path: Path) -> None:
    run = learn_in_process(tmp_path / "run")
    learned = read_domain_file(
        run.files.learned_domain,
        types=domain.types,
        predicates=domain.predicates,
        controllers=domain.controllers,
    )
    done = apl_here("pddl-compare", "--run", tmp_path / "run")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] == f"{run.files.learned_domain} against the reference operators of pickplace1d:"
    assert lines[1:] == compare(learned, domain.reference_operators()).describe()
    for op in learned:  # every learned operator has its line
        assert any(
            line.startswith(f"{op.name} ") or line.startswith(f"{op.name}:") for line in lines
        )


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((), "give exactly one of --run RUN (learned operators) or --file FILE"),
        (("--file", "{tmp}/x.pddl"), "--file needs --domain"),
        (("--run", "{tmp}", "--domain", "blocks"), "--domain goes with --file"),
        (("--file", "{tmp}/missing.pddl", "--domain", "blocks"), "missing.pddl: cannot read"),
        (("--run", "{tmp}/missing"), "missing is not a run directory"),
        (("--file", "{tmp}/x.pddl", "--domain", "nowhere"), "unknown domain 'nowhere'"),
    ],
)
def test_bad_input_is_one_line(args: tuple[str, ...], message: str, tmp_path: Path) -> None:
    given = [a.format(tmp=tmp_path) for a in args]
    assert message in one_line_error(apl_here("pddl-compare", *given))


def test_a_file_of_another_domain_is_refused_at_its_line(
    domain: PickPlace1D, tmp_path: Path
) -> None:
    path = tmp_path / "pp.pddl"
    path.write_text(
        domain_pddl(domain.name, domain.types, domain.predicates, domain.reference_operators())
    )
    line = one_line_error(apl_here("pddl-compare", "--file", path, "--domain", "blocks"))
    assert f"{path}:" in line and "is not one of this domain's" in line
