"""Effect checks (beyond the paper): asking the expert about what learned operators change
catches an operator learned from a recurring misjudgement, and asks each atom once."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import apl
from apl.abstraction import Interpretation
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import BLOCKS, COVERS, TARGETS
from apl.expert import OracleExpert
from apl.explore.effects import effect_queries
from apl.learning.dataset import AtomDataset, Transition
from apl.learning.operator_learning import Partition, equal_up_to_renaming, learn_operators
from apl.structs import GroundAtom, Object, State
from tests.test_loop import metrics, small

PER_OPERATOR = 3


def _misjudging(domain: PickPlace1D, wrong: set[int]) -> Interpretation:
    """The expert's interpretation, but ``Covers(b1, t1)`` the other way round in the
    states whose ids are in ``wrong``: a classifier's recurring, confident error."""
    expert = domain.expert_interpretation()
    atom = (BLOCKS[1], TARGETS[1])

    def covers(state: State, groundings: Sequence[tuple[Object, ...]]) -> np.ndarray:
        truth = expert[COVERS](state, groundings)
        flip = np.array([id(state) in wrong and g == atom for g in groundings], dtype=bool)
        return truth ^ flip

    return {**expert, COVERS: covers}


def _disagreements(
    queries: list[tuple[State, list[GroundAtom]]], one: Interpretation, other: Interpretation
) -> int:
    return sum(
        int(one[a.predicate](state, [a.objects])[0] != other[a.predicate](state, [a.objects])[0])
        for state, atoms in queries
        for a in atoms
    )


def _expert_answers(
    domain: PickPlace1D, queries: list[tuple[State, list[GroundAtom]]]
) -> AtomDataset:
    expert = OracleExpert(domain.expert_interpretation())
    data = AtomDataset()
    for state, atoms in queries:
        for atom, label in expert.answer(state, atoms):
            data.add(state, atom, label)
    return data


def test_effect_checks_ask_about_the_atom_a_spurious_operator_was_learned_from(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """Misjudge ``Covers(b1, t1)`` as true in the states that a dozen picks of b1 reach:
    those picks form an operator that adds the misjudged atom, and its checks ask about an
    atom that the expert answers otherwise; the right operators' checks find nothing to
    correct. (The places that follow those picks hide their real ``Covers`` effect and
    form a place-without-covering operator: effect checks cannot see an effect that is
    missing, only one that is claimed; docs/results.md.)"""
    expert = domain.expert_interpretation()
    picks = [t for t in demos if t.state[BLOCKS[1]][2] < 0.5 < t.next_state[BLOCKS[1]][2]]
    wrong = {id(t.next_state) for t in picks[:12]}
    faulty = _misjudging(domain, wrong)
    right = [p.operator for p in learn_operators(demos, domain.predicates, expert, 1)]
    learned = learn_operators(demos, domain.predicates, faulty, 1)

    def claims_covers(p: Partition) -> bool:
        return any(a.predicate == COVERS for a in p.operator.add_effects)

    found = {p.operator.name: _disagreements(effect_queries([p], [], PER_OPERATOR), expert, faulty)
             for p in learned}  # fmt: skip
    spurious = [
        p for p in learned if not any(equal_up_to_renaming([p.operator], [r]) for r in right)
    ]
    assert any(claims_covers(p) for p in spurious), "the misjudged atom forms an operator"
    for p in learned:
        if p in spurious and claims_covers(p):
            assert found[p.operator.name] > 0, p.operator
        elif p not in spurious:
            assert found[p.operator.name] == 0, p.operator


def test_effect_checks_ask_each_atom_once_and_only_of_the_first_transitions(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """Every query is an add or delete effect of one of an operator's first transitions,
    in the state before or after; none is asked twice, and once the expert has answered
    them all, a second round asks nothing."""
    partitions: list[Partition] = learn_operators(
        demos, domain.predicates, domain.expert_interpretation(), 1
    )
    queries = effect_queries(partitions, [], PER_OPERATOR)
    allowed = set()
    for p in partitions:
        for seg in p.segments[:PER_OPERATOR]:
            ground = p.operator.ground(seg.objects)
            for state in (seg.transition.state, seg.transition.next_state):
                allowed |= {(id(state), a) for a in ground.add_effects | ground.delete_effects}
    asked = [(id(state), a) for state, atoms in queries for a in atoms]
    assert asked and len(asked) == len(set(asked))
    assert set(asked) == allowed
    assert len({id(state) for state, _ in queries}) == len(queries)  # one query per state
    assert effect_queries(partitions, _expert_answers(domain, queries), PER_OPERATOR) == []
    assert effect_queries(partitions, [], 1) != queries  # fewer transitions, fewer queries


def test_a_run_with_effect_checks_asks_more_and_resumes_exactly(tmp_path: Path) -> None:
    """The checks' questions are counted in the query cost, and their share of it on its
    own (a line the paper's runs do not write); a run stopped after an episode and resumed
    writes the same metrics as one that was not stopped."""
    config = small(transitions=12, effect_checks=2).to_json()
    apl.learn(small(transitions=12).to_json(), out=tmp_path / "plain")
    apl.learn(config, out=tmp_path / "whole")
    plain, whole = metrics(tmp_path / "plain"), metrics(tmp_path / "whole")
    assert whole[-1]["query_cost"] > plain[-1]["query_cost"]
    assert 0 < whole[-1]["effect_check_queries"] < whole[-1]["query_cost"]
    assert whole[0]["effect_check_queries"] == 0  # no checks after the initial training
    assert not any("effect_check_queries" in line for line in plain)

    class Stop(Exception):
        pass

    def stop_after_episode_1(summary: dict[str, Any]) -> None:
        if summary["episode"] == 1:
            raise Stop

    with pytest.raises(Stop):
        apl.learn(config, out=tmp_path / "stopped", on_progress=stop_after_episode_1)
    apl.learn(out=tmp_path / "stopped", resume=True)
    assert metrics(tmp_path / "stopped") == whole
