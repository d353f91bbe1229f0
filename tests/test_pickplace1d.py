"""PickPlace1D behaves as the paper's appendix describes."""

from __future__ import annotations

import numpy as np
import pytest

from apl.abstraction import abstract, goal_holds
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import BLOCKS, PICK_PLACE, ROBOT_OBJ, TARGETS, held_block
from apl.structs import State


def test_initial_states_follow_the_appendix(domain: PickPlace1D) -> None:
    tasks = domain.sample_tasks("test", 200, seed=0)
    holding = 0
    for task in tasks:
        s = task.init
        assert [s[b][1] for b in BLOCKS] == [0.1, 0.07]
        assert [s[t][1] for t in TARGETS] == [0.05, 0.03]
        for b in BLOCKS:
            for t in TARGETS:
                assert abs(s[b][0] - s[t][0]) >= (s[b][1] + s[t][1]) / 2  # no overlap
        assert abs(s[BLOCKS[0]][0] - s[BLOCKS[1]][0]) >= (0.1 + 0.07) / 2
        assert all(0.0 <= s[o][0] <= 1.0 for o in (*BLOCKS, *TARGETS))
        holding += held_block(s) is not None
        assert 1 <= len(task.goal) <= 2
    assert 0.65 < holding / len(tasks) < 0.85


def test_task_streams_are_seeded_and_separate(domain: PickPlace1D) -> None:
    a = domain.sample_tasks("test", 5, seed=3)
    b = domain.sample_tasks("test", 5, seed=3)
    c = domain.sample_tasks("explore", 5, seed=3)
    assert all(x.init.allclose(y.init) and x.goal == y.goal for x, y in zip(a, b, strict=True))
    assert not any(x.init.allclose(y.init) for x, y in zip(a, c, strict=True))


def test_demonstrations_reach_their_goals_in_one_to_four_actions(domain: PickPlace1D) -> None:
    expert = domain.expert_interpretation()
    for task in domain.sample_tasks("demo", 50, seed=0):
        plan = domain.demonstrate(task)
        assert 1 <= len(plan) <= 4
        state = task.init
        for action in plan:
            state = domain.simulate(state, action)
        assert goal_holds(state, task.goal, expert)


def test_pick_then_partial_place_gives_partial_overlap(domain: PickPlace1D) -> None:
    """A grasp far from the block's centre leaves the target partly uncovered; a centred
    grasp, placed the same way, covers it. Nothing is in the way of either place."""
    s = State(
        {
            BLOCKS[0]: [0.1, 0.1, 0.0],
            BLOCKS[1]: [0.9, 0.07, 0.0],
            TARGETS[0]: [0.4, 0.05],
            TARGETS[1]: [0.65, 0.03],
            ROBOT_OBJ: [0.5, 0.5, 1.0],
        }
    )
    b, t = BLOCKS[0], TARGETS[0]
    expert = domain.expert_interpretation()
    hand_empty, covers = domain.predicate("HandEmpty")(ROBOT_OBJ), domain.predicate("Covers")(b, t)
    for offset, covered in ((0.045, False), (0.0, True)):
        s1 = domain.simulate(s, PICK_PLACE.action((), [s[b][0] + offset]))
        assert held_block(s1) == b
        s2 = domain.simulate(s1, PICK_PLACE.action((), [s[t][0]]))
        assert held_block(s2) is None, "nothing is in the way: the place happens"
        assert s2[b][0] == pytest.approx(s[t][0] - offset)  # the block keeps its grasp offset
        atoms = abstract(s2, domain.predicates, expert)
        assert hand_empty in atoms
        assert (covers in atoms) == covered, offset


def test_actions_elsewhere_do_nothing_and_bounds_are_enforced(domain: PickPlace1D) -> None:
    task = domain.sample_tasks("test", 1, seed=0)[0]
    s = task.init
    empty = [
        x
        for x in np.linspace(0, 1, 201)
        if domain.simulate(s, PICK_PLACE.action((), [x])).allclose(s)
    ]
    assert empty  # somewhere the hand meets nothing
    with pytest.raises(ValueError, match="outside"):
        PICK_PLACE.action((), [1.5])


def test_transition_noise_moves_placed_blocks() -> None:
    noisy = PickPlace1D(transition_noise=0.015, noise_seed=0)
    exact = PickPlace1D()
    task = next(t for t in exact.sample_tasks("test", 50, 0) if held_block(t.init) is not None)
    plan = exact.demonstrate(task)
    a = exact.simulate(task.init, plan[0])
    b = noisy.simulate(task.init, plan[0])
    assert not a.allclose(b)
