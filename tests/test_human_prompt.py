"""What a person answering as the expert sees with each query: where the run stands, the
picture's path, a counter, the predicate's meaning with the atom's arguments named and
their features; a resumed run says how many saved answers it reuses. Each built-in domain
gives every predicate a meaning."""

from __future__ import annotations

import functools
import io
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest

from apl.abstraction import all_ground_atoms
from apl.config import LearnConfig
from apl.domain import Domain
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import BLOCK, COVERS, HAND_EMPTY, HOLDING, ROBOT, TARGET
from apl.human import HumanExpert, Position, meaning_of, state_key
from apl.loop import Run, build
from apl.pictures import picture
from apl.registry import Registry
from apl.structs import Object, State

REGISTRY = Registry.discover(use_env=False)
B0, T0, ROB = Object("b0", BLOCK), Object("t0", TARGET), Object("rob", ROBOT)
STATE = State({B0: [0.3, 0.1, 0.0], T0: [0.31, 0.05], ROB: [0.3, 0.5, 1.0]})
QUERY = [COVERS(B0, T0), HOLDING(ROB, B0), HAND_EMPTY(ROB)]


def _person(run_dir: Path, replies: str) -> tuple[HumanExpert, io.StringIO]:
    shown = io.StringIO()
    person = HumanExpert(
        run_dir,
        render=lambda state: np.zeros((4, 4, 3), dtype=np.uint8),
        stdin=io.StringIO(replies),
        stdout=shown,
        meanings=PickPlace1D.predicate_meanings,
    )
    person.position = lambda: Position(2, 5, 4, 15)
    return person, shown


def test_each_query_shows_its_counter_meaning_arguments_and_picture(tmp_path: Path) -> None:
    person, shown = _person(tmp_path, "y\nn\ny\n")
    assert person.answer(STATE, QUERY) == [(QUERY[0], True), (QUERY[1], False), (QUERY[2], True)]
    text = shown.getvalue()
    assert "The robot asks about this state (episode 2 of 5, transitions 4 of 15):" in text
    picture = tmp_path / "queries" / f"{next(iter(person.known))[0]}.png"
    assert f"  picture: {picture}\n" in text and picture.is_file()
    for number, atom in enumerate(QUERY, start=1):
        assert f"[query {number} of 3 in this state; {number - 1} answer(s) given so far]" in text
        assert f"  {atom}: {meaning_of(atom, PickPlace1D.predicate_meanings)}\n" in text
    covers = text[text.index("  Covers(b0, t0): ") : text.index("Is Covers(b0, t0) true?")]
    assert "block b0 is down (held=0) and spans target t0" in covers
    assert covers.splitlines()[1:] == [
        "    b0 (block): pose=0.3, width=0.1, held=0",
        "    t0 (target): pose=0.31, width=0.05",
    ]


def test_a_resumed_person_is_told_the_saved_answers_and_asked_only_the_rest(
    tmp_path: Path,
) -> None:
    first, _ = _person(tmp_path, "y\nn\n")
    with pytest.raises(KeyboardInterrupt):  # the input ends before the third answer
        first.answer(STATE, QUERY)
    again, shown = _person(tmp_path, "y\n")
    assert again.answer(STATE, QUERY) == [(QUERY[0], True), (QUERY[1], False), (QUERY[2], True)]
    text = shown.getvalue()
    assert text.count("saved answer(s)") == 1
    assert f"2 saved answer(s) in {tmp_path / 'human_answers.jsonl'} are reused" in text
    assert "(2 atom(s) of this state have saved answers, not asked again)" in text
    assert "[query 1 of 1 in this state; 2 answer(s) given so far]" in text
    assert text.count("true? [y/n/s]") == 1
    later, shown = _person(tmp_path, "")
    later.answer(STATE, QUERY)  # nothing left to ask: the saved answers are said, no state
    assert "3 saved answer(s)" in shown.getvalue() and "The robot asks" not in shown.getvalue()


def test_a_predicate_without_a_meaning_says_so(tmp_path: Path) -> None:
    shown = io.StringIO()
    HumanExpert(tmp_path, stdin=io.StringIO("s\n"), stdout=shown).answer(STATE, QUERY[2:])
    assert (
        "  HandEmpty(rob): (the domain gives HandEmpty no meaning in words)\n" in shown.getvalue()
    )
    assert meaning_of(QUERY[0], {"Covers": "{1} under {0}, {2} kept"}) == "t0 under b0, {2} kept"


@pytest.mark.parametrize("name", ["pickplace1d", "blocks", "two_rooms"])
def test_every_built_in_domain_gives_each_predicate_one_line_naming_its_arguments(
    name: str,
) -> None:
    domain: Domain = REGISTRY.create("domains", name)
    try:
        meanings = domain.predicate_meanings
        assert sorted(meanings) == sorted(p.name for p in domain.predicates)
        for predicate in domain.predicates:
            text = meanings[predicate.name]
            assert "\n" not in text and len(text) <= 160, text
            atom = predicate(*(Object(f"arg{i}", t) for i, t in enumerate(predicate.types)))
            named = meaning_of(atom, meanings)
            assert named is not None and "{" not in named, text
            assert all(f"arg{i}" in named for i in range(predicate.arity)), text
    finally:
        domain.close()


def test_a_run_with_a_person_gives_the_domain_s_meanings_and_the_counter(tmp_path: Path) -> None:
    config = LearnConfig(expert="human", transitions=6, eval_tasks=1)
    parts = build(config, REGISTRY, tmp_path / "run")
    assert isinstance(parts.expert, HumanExpert)
    assert parts.expert.meanings is PickPlace1D.predicate_meanings
    run = Run(config, tmp_path / "run", parts)
    assert parts.expert.position is not None
    assert parts.expert.position() == Position(1, run.max_episodes, 0, 6)
    assert str(parts.expert.position()) == "episode 1 of 2, transitions 0 of 6"


def test_each_question_has_a_picture_with_the_atom_asked_and_its_arguments_marked(
    tmp_path: Path,
) -> None:
    """With the domain's question pictures (as ``apl learn --expert human`` gives), each
    question writes its own picture, captioned and with its arguments marked, beside the
    state's."""
    domain = PickPlace1D()
    state = domain.sample_task("test", np.random.default_rng(0)).init
    atoms = [a for a in all_ground_atoms(domain.predicates, state.objects) if a.predicate == COVERS]
    shown = io.StringIO()
    person = HumanExpert(
        tmp_path,
        render=domain.render,
        stdin=io.StringIO("y\nn\ny\nn\n"),
        stdout=shown,
        picture=functools.partial(picture, domain),
    )
    person.answer(state, atoms)
    key = state_key(state)
    paths = [tmp_path / "queries" / f"{key}-{n}.png" for n in (1, 2)]
    for path in paths:
        assert f"  picture of the question: {path}\n" in shown.getvalue() and path.is_file()
    plain = plt.imread(tmp_path / "queries" / f"{key}.png")
    first, second = (plt.imread(path) for path in paths)
    assert first.shape[0] > plain.shape[0]  # a caption band beneath the state
    assert not np.array_equal(first, second)  # another atom: another caption and marks
    domain.close()
