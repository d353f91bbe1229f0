"""Edited and foreign PDDL: ``apl plan --domain-file`` uses it, or refuses it in one line.

A user may replace a run's learned operators with a hand-edited ``domain.pddl``. These
tests show that a valid edit is what the planner then plans with (an operator that keeps
its learned name keeps its learned sampler), and that each kind of malformed file is
refused with exit code 2 and one line naming the file, the line and what is wrong.
Property tests (hypothesis) generate random vocabularies and operator sets and show that
the writer's output always parses with unified-planning and pyperplan and reads back to
exactly the operators written.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pyperplan.pddl.parser import Parser
from reliability_support import apl_here, learn_in_process, one_line_error
from unified_planning.environment import get_environment
from unified_planning.io import PDDLReader

from apl.domains.pickplace1d import PickPlace1D
from apl.loop import learned_planner
from apl.operators import Operator
from apl.pddl.reader import read_domain, read_domain_file
from apl.pddl.writer import domain_pddl, pddl_name
from apl.planning.bilevel import BilevelConfig, BilevelPlanner
from apl.registry import Registry
from apl.structs import Controller, LiftedAtom, Predicate, Type, Variable

get_environment().credits_stream = None
get_environment().error_used_name = False


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("pddl") / "run"
    learn_in_process(path)
    return path


def _reference_text() -> str:
    d = PickPlace1D()
    return domain_pddl(d.name, d.types, d.predicates, d.reference_operators())


def _plan(run_dir: Path, domain_file: Path, *more: str | Path) -> dict[str, object]:
    result = apl_here(
        "plan", "--run", run_dir, "--domain-file", domain_file, "--tasks", "3", "--json", *more
    )
    assert result.returncode == 0, result.stderr
    report: dict[str, object] = json.loads(result.stdout)
    return report


# --- an edited domain is what the planner plans with ---------------------------------------


def test_a_foreign_domain_file_is_what_the_planner_gets(run_dir: Path, tmp_path: Path) -> None:
    edited = tmp_path / "reference.pddl"
    edited.write_text(_reference_text())
    report = _plan(run_dir, edited, "--out", tmp_path / "out")
    assert report["tasks"] == 3
    d = PickPlace1D()
    written = read_domain_file(
        tmp_path / "out" / "domain.pddl",
        types=d.types,
        predicates=d.predicates,
        controllers=d.controllers,
    )
    assert written == d.reference_operators()


def test_an_edit_that_removes_the_goal_effect_makes_every_task_unsolvable(
    run_dir: Path, tmp_path: Path
) -> None:
    text = _reference_text()
    broken = text.replace("(Covers ?block ?target)\n", "", 1)
    assert broken != text
    edited = tmp_path / "no-covers.pddl"
    edited.write_text(broken)
    report = _plan(run_dir, edited, "--out", tmp_path / "out")
    outcomes = json.loads((tmp_path / "out" / "results.json").read_text())["outcomes"]
    assert report["solved"] == 0
    planned = [o for o in outcomes if o["failure"] == "planning"]
    assert planned and all("unsolvable" in o["reason"] for o in planned)


def test_edited_operators_keep_the_learned_sampler_of_their_name(
    run_dir: Path, tmp_path: Path
) -> None:
    learned = (run_dir / "learned" / "domain.pddl").read_text()
    edited = tmp_path / "edited.pddl"
    # rename every operator but the first; each renamed one samples uniformly
    names = [line.split()[1] for line in learned.splitlines() if "(:action" in line]
    text = learned
    for name in names[1:]:
        text = text.replace(f"(:action {name}\n", f"(:action {name}Edited\n")
    edited.write_text(text)
    registry = Registry.discover(use_env=False)
    planner = registry.create("planners", "pyperplan")
    _, before = learned_planner(run_dir, registry, planner, BilevelConfig())
    _, after = learned_planner(run_dir, registry, planner, BilevelConfig(), edited)
    samplers = {op.name: op.sampler for op in before.operators}
    assert [op.name for op in after.operators] == [names[0]] + [f"{n}Edited" for n in names[1:]]
    first = after.operators[0]
    assert first.sampler is not None and type(first.sampler) is type(samplers[names[0]])
    assert all(op.sampler is None for op in after.operators[1:])


@pytest.mark.parametrize("planner", ["pyperplan", "fast-downward"])
@pytest.mark.parametrize("names", [("Pick__Fast", "Place__x"), ("and_", "Not")])
def test_operators_named_like_compiled_copies_or_keywords_still_plan(
    planner: str, names: tuple[str, str]
) -> None:
    """A user may name an operator anything: ``__`` is also what plan forbidding puts
    between an operator and its copy's tag, and ``and_`` is also ``and``'s escape."""
    d = PickPlace1D()
    renamed = [
        Operator(n, op.parameters, op.preconditions, op.add_effects, op.delete_effects,
                 op.controller, op.controller_args, op.sampler)
        for n, op in zip(names, d.reference_operators(), strict=True)
    ]  # fmt: skip
    text = domain_pddl(d.name, d.types, d.predicates, renamed)
    back = read_domain(text, types=d.types, predicates=d.predicates, controllers=d.controllers)
    assert back == renamed
    bilevel = BilevelPlanner(
        domain_name=d.name,
        types=d.types,
        predicates=d.predicates,
        operators=[op.with_sampler(r.sampler) for op, r in zip(back, renamed, strict=True)],
        interpretation=d.expert_interpretation(),
        simulate=d.simulate,
        planner=Registry.discover(use_env=False).create("planners", planner),
    )
    tasks = d.sample_tasks("test", 3, seed=0)
    results = [bilevel.plan(task, np.random.default_rng(i)) for i, task in enumerate(tasks)]
    assert all(r.solved for r in results), [r.reason for r in results]


# --- malformed files: one line with the file, the line and what is wrong -------------------

Edit = Callable[[str], str]

MALFORMED: dict[str, tuple[Edit, int, str]] = {
    "syntax error": (
        lambda t: t.replace("(HandEmpty ?robot))\n    :effect", "(HandEmpty ?robot)\n    :effect"),
        20,
        "Expected ')'",
    ),
    "misspelt keyword": (lambda t: t.replace(":parameters", ":paramters", 1), 12, ":parameters"),
    "undeclared predicate": (
        lambda t: t.replace("(and (HandEmpty ?robot))", "(and (Flying ?robot))", 1),
        13,
        "Flying is not a declared predicate",
    ),
    "predicate not the domain's": (
        lambda t: t.replace(
            "    (HandEmpty ?x0 - robot)\n",
            "    (HandEmpty ?x0 - robot)\n    (Flying ?x0 - robot)\n",
        ).replace("(and (HandEmpty ?robot))", "(and (Flying ?robot))", 1),
        12,
        "predicate flying is not one of this domain's (Covers, Holding, HandEmpty)",
    ),
    "undeclared type": (
        lambda t: t.replace("?robot - robot ?block - block)", "?robot - droid ?block - block)", 1),
        12,
        "type: droid",
    ),
    "type not the domain's": (
        lambda t: (
            t.replace(
                "(:types block target robot)", "(:types block target robot droid)"
            ).removesuffix(")\n")
            + "  ; controller: PickPlace()\n  (:action Wave\n    :parameters (?d - droid)\n"
            "    :precondition (and)\n    :effect (and))\n)\n"
        ),
        29,
        "action Wave: parameter ?d has unknown type droid",
    ),
    "wrong arity": (
        lambda t: t.replace("(and (HandEmpty ?robot))", "(and (HandEmpty ?robot ?block))", 1),
        13,
        "arity 1 but 2",
    ),
    "argument of the wrong type": (
        lambda t: t.replace("(Holding ?robot ?block)\n", "(Holding ?block ?robot)\n", 1),
        15,
        "not well-formed",
    ),
    "undeclared variable": (
        lambda t: t.replace("(and (HandEmpty ?robot))", "(and (HandEmpty ?r))", 1),
        13,
        "Undefined name found: r",
    ),
    "negative precondition": (
        lambda t: t.replace("(and (HandEmpty ?robot))", "(and (not (HandEmpty ?robot)))", 1),
        11,
        "only positive atoms",
    ),
    "unknown controller": (
        lambda t: t.replace("; controller: PickPlace()", "; controller: Teleport()", 1),
        10,
        "controller Teleport does not exist; this domain has PickPlace",
    ),
    "controller comment missing": (
        lambda t: t.replace("  ; controller: PickPlace()\n  (:action Place", "  (:action Place"),
        19,
        "no '; controller: NAME(?args)' comment",
    ),
    "controller argument not a parameter": (
        lambda t: t.replace("; controller: PickPlace()", "; controller: PickPlace(?arm)", 1),
        11,
        "controller argument 'arm' is not a parameter",
    ),
    "empty file": (lambda t: "", 1, "Expected '('"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_a_malformed_domain_file_is_refused_in_one_line(
    run_dir: Path, tmp_path: Path, case: str
) -> None:
    edit, line, what = MALFORMED[case]
    text = _reference_text()
    bad = edit(text)
    assert bad != text
    path = tmp_path / "edited.pddl"
    path.write_text(bad)
    error = one_line_error(apl_here("plan", "--run", run_dir, "--domain-file", path))
    assert f"{path}:{line}: " in error and what in error, error


def test_a_missing_domain_file_is_refused_in_one_line(run_dir: Path, tmp_path: Path) -> None:
    error = one_line_error(
        apl_here("plan", "--run", run_dir, "--domain-file", tmp_path / "nope.pddl")
    )
    assert f"{tmp_path / 'nope.pddl'}: cannot read" in error


NESTED = "(and " * 100_000 + "(HandEmpty ?robot)" + ")" * 100_000

#: a file that is not text, or nests deeper than the parser's stack: (its bytes, line, what)
UNREADABLE: dict[str, tuple[bytes, int, str]] = {
    "not UTF-8": (
        _reference_text()
        .replace("(HandEmpty ?robot))", "(HandEmpty ?r\xf6bot))", 1)
        .encode("latin-1"),
        13,
        "not UTF-8 text (byte 0xf6",
    ),
    "nested 100,000 deep": (
        _reference_text().replace("(and (HandEmpty ?robot))", NESTED, 1).encode(),
        13,
        "parentheses nested more than 32 deep",
    ),
}


@pytest.mark.parametrize("case", list(UNREADABLE))
def test_a_file_that_is_not_text_or_nests_too_deep_is_refused_in_one_line(
    run_dir: Path, tmp_path: Path, case: str
) -> None:
    """Not a UnicodeDecodeError or "maximum recursion depth exceeded" without a line."""
    content, line, what = UNREADABLE[case]
    path = tmp_path / "edited.pddl"
    path.write_bytes(content)
    error = one_line_error(apl_here("plan", "--run", run_dir, "--domain-file", path))
    assert f"{path}:{line}: {what}" in error, error


def test_formulas_nested_up_to_the_limit_still_read() -> None:
    """A precondition nested 28 deep (31 with the domain, the action and the atom) reads
    back to the reference operators."""
    d = PickPlace1D()
    deep = "(and " * 28 + "(HandEmpty ?robot)" + ")" * 28
    text = _reference_text().replace("(and (HandEmpty ?robot))", deep, 1)
    read = read_domain(text, types=d.types, predicates=d.predicates, controllers=d.controllers)
    assert read == list(d.reference_operators())


# --- property: random operator sets round-trip through the writer -------------------------

#: PDDL words a name could collide with, in mixed case; the writer must escape them
TRICKY = ["and", "Not", "OR", "object", "either", "domain", "define", "action", "effect",
          "forall", "exists", "when", "imply", "number", "preconditions", "types", "init",
          "and_", "Object__"]  # fmt: skip
NAMES = st.one_of(
    st.from_regex(r"[A-Za-z][A-Za-z0-9_]{0,5}", fullmatch=True), st.sampled_from(TRICKY)
)
VARIABLES = st.from_regex(r"[a-z][a-z0-9_]{0,4}", fullmatch=True)
Vocabulary = tuple[str, list[Type], list[Predicate], list[Controller], list[Operator]]


@st.composite
def vocabularies(draw: st.DrawFn) -> Vocabulary:
    """A domain name, types, predicates and controllers over the types, and operators.

    At least one predicate: unified-planning refuses an empty ``(:predicates)`` and
    pyperplan a domain without one, and no apl domain lacks predicates (its tasks' goals
    are atoms). Names are distinct in PDDL's spelling, as :class:`Names` demands.
    """
    sizes = [draw(st.integers(low, high)) for low, high in ((1, 3), (1, 4), (1, 2), (1, 4))]
    spelled = st.lists(
        NAMES,
        min_size=sum(sizes) + 1,
        max_size=sum(sizes) + 1,
        unique_by=lambda n: pddl_name(n).lower(),
    )
    names = draw(spelled)
    n_types, n_preds, n_ctrls, _ = sizes
    types = [Type(n, ("f",)) for n in names[1 : 1 + n_types]]
    type_lists = st.lists(st.sampled_from(types), max_size=3)
    predicates = [Predicate(n, tuple(draw(type_lists))) for n in names[1 + n_types :][:n_preds]]
    controllers = [
        Controller(n, tuple(draw(type_lists)), (0.0,), (1.0,))
        for n in names[1 + n_types + n_preds :][:n_ctrls]
    ]
    operators = [
        draw(operators_over(n, types, predicates, controllers))
        for n in names[1 + n_types + n_preds + n_ctrls :]
    ]
    return names[0], types, predicates, controllers, operators


@st.composite
def operators_over(
    draw: st.DrawFn,
    name: str,
    types: list[Type],
    predicates: list[Predicate],
    controllers: list[Controller],
) -> Operator:
    """An operator driving one of ``controllers``, with atoms over its own parameters.

    Each atom is a precondition, an add effect, a delete effect, a precondition that is
    deleted, or unused; never both added and deleted (learned operators never are).
    """
    controller = draw(st.sampled_from(controllers))
    n_ctrl = len(controller.types)
    var_names = draw(st.lists(VARIABLES, min_size=n_ctrl, max_size=n_ctrl + 3, unique=True))
    ctrl_vars = [Variable(f"?{v}", t) for v, t in zip(var_names, controller.types, strict=False)]
    params = ctrl_vars + [
        Variable(f"?{v}", draw(st.sampled_from(types))) for v in var_names[n_ctrl:]
    ]
    atoms: dict[LiftedAtom, str] = {}
    for pred in predicates:
        for _ in range(draw(st.integers(0, 2))):
            choices = [[v for v in params if v.type == t] for t in pred.types]
            if all(choices):
                atom = LiftedAtom(pred, tuple(draw(st.sampled_from(c)) for c in choices))
                atoms[atom] = draw(st.sampled_from(["pre", "add", "del", "pre+del", "none"]))
    return Operator(
        name,
        tuple(params),
        frozenset(a for a, role in atoms.items() if role.startswith("pre")),
        frozenset(a for a, role in atoms.items() if role == "add"),
        frozenset(a for a, role in atoms.items() if role.endswith("del")),
        controller,
        tuple(ctrl_vars),
    )


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vocabulary=vocabularies())
def test_random_operator_sets_parse_and_read_back(
    tmp_path_factory: pytest.TempPathFactory, vocabulary: Vocabulary
) -> None:
    name, types, predicates, controllers, operators = vocabulary
    text = domain_pddl(name, types, predicates, operators)
    parsed = PDDLReader().parse_problem_string(text)
    assert [a.name.lower() for a in parsed.actions] == [
        pddl_name(op.name).lower() for op in operators
    ]
    folder = tmp_path_factory.mktemp("pyperplan")
    (folder / "domain.pddl").write_text(text)
    domain = Parser(str(folder / "domain.pddl")).parse_domain()
    assert set(domain.actions) == {pddl_name(op.name).lower() for op in operators}
    back = read_domain(text, types=types, predicates=predicates, controllers=controllers)
    assert back == operators
