"""Emitted PDDL parses with unified-planning and pyperplan, and reads back to what was written."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest
from pyperplan.pddl.parser import Parser
from unified_planning.environment import get_environment
from unified_planning.io import PDDLReader

from apl.abstraction import abstract
from apl.domains.pickplace1d import PickPlace1D
from apl.pddl.reader import PDDLError, read_domain
from apl.pddl.writer import Names, domain_pddl, pddl_name, problem_pddl

get_environment().credits_stream = None
get_environment().error_used_name = False


@pytest.fixture(scope="module")
def texts() -> tuple[str, list[str]]:
    d = PickPlace1D()
    domain = domain_pddl(d.name, d.types, d.predicates, d.reference_operators())
    problems = []
    for i, task in enumerate(d.sample_tasks("test", 10, seed=0)):
        init = abstract(task.init, d.predicates, d.expert_interpretation())
        problems.append(problem_pddl(d.name, f"task{i}", task.objects, init, task.goal))
    return domain, problems


def test_unified_planning_parses_every_file(texts: tuple[str, list[str]]) -> None:
    domain, problems = texts
    for problem in problems:
        parsed = PDDLReader().parse_problem_string(domain, problem)
        assert {a.name.lower() for a in parsed.actions} == {"pick", "place"}
        assert len(list(parsed.all_objects)) == 5


def test_pyperplan_parses_every_file(texts: tuple[str, list[str]], tmp_path: Path) -> None:
    domain, problems = texts
    (tmp_path / "d.pddl").write_text(domain)
    for problem in problems:
        (tmp_path / "p.pddl").write_text(problem)
        parser = Parser(str(tmp_path / "d.pddl"), str(tmp_path / "p.pddl"))
        parsed = parser.parse_problem(parser.parse_domain())
        assert set(parsed.domain.actions) == {"pick", "place"}
        assert len(parsed.objects) == 5


def test_domain_reads_back_to_the_same_operators(texts: tuple[str, list[str]]) -> None:
    d = PickPlace1D()
    back = read_domain(texts[0], types=d.types, predicates=d.predicates, controllers=d.controllers)
    assert back == d.reference_operators()
    assert [op.name for op in back] == ["Pick", "Place"]


def test_writing_is_deterministic() -> None:
    d = PickPlace1D()
    one = domain_pddl(d.name, d.types, d.predicates, d.reference_operators())
    two = domain_pddl(d.name, d.types, d.predicates, list(d.reference_operators()))
    assert one == two


def test_keywords_are_escaped_and_names_round_trip() -> None:
    assert pddl_name("and") == "and_"
    names = Names()
    names.add("Covers")
    assert names.lookup("covers") == "Covers"
    with pytest.raises(ValueError, match="differ only in case"):
        names.add("covers")


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("(Holding ?robot ?block)\n", "(Holding ?robot ?block", 1), "<domain>"),
        (
            lambda t: t.replace(
                ":precondition (and (HandEmpty ?robot))", ":precondition (and (Flying ?robot))"
            ),
            "<domain>:13: Flying is not a declared predicate",
        ),
        (
            lambda t: t.replace(
                "; controller: PickPlace()\n  (:action Pick",
                "; controller: Teleport()\n  (:action Pick",
            ),
            "controller Teleport does not exist",
        ),
        (
            lambda t: t.replace(
                "(HandEmpty ?robot))\n    :effect", "(HandEmpty ?robot ?robot))\n    :effect"
            ),
            "<domain>",
        ),
    ],
)
def test_bad_pddl_is_refused_with_one_clear_line(
    texts: tuple[str, list[str]], edit: Callable[[str], str], message: str
) -> None:
    d = PickPlace1D()
    with pytest.raises(PDDLError, match=message) as info:
        read_domain(
            edit(texts[0]), types=d.types, predicates=d.predicates, controllers=d.controllers
        )
    assert "\n" not in str(info.value)
