"""The options of Blocks and Two Rooms where the paper is silent (docs/deviations.md).

Two Rooms' dial stays at the dial room's centre unless built with ``dial="moving"``; the
robot's ``fingers`` feature is 1 open and 0 closed unless built with ``fingers="metres"``;
Blocks' robot pose is the grasp point unless built with ``robot_pose="fixed"``.
Each option changes only what it names: the physics, the tasks' other features and the
expert's answers stay the same.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import numpy as np
import pytest

from apl.abstraction import abstract, goal_holds
from apl.domain import Domain
from apl.domains.blocks import Blocks
from apl.domains.blocks import world as blocks_world
from apl.domains.pybullet_world.tabletop import (
    BLOCK,
    FINGER_FEATURES,
    FINGERS_CLOSED,
    FINGERS_OPEN,
    finger_feature,
    tower_goal,
)
from apl.domains.two_rooms import TwoRooms
from apl.domains.two_rooms import world as tr
from apl.learning.dataset import Transition
from apl.learning.operator_learning import equal_up_to_renaming, learn_operators
from apl.planning.bilevel import BilevelPlanner
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.registry import Registry
from apl.structs import Object, State, Task
from apl.testing import check_domain

REGISTRY = Registry.discover(use_env=False)


@pytest.fixture(scope="module")
def built() -> Iterator[dict[str, Domain]]:
    """Each PyBullet domain with its defaults and with every departure, through the registry
    (as a run builds its domain)."""
    made: dict[str, Domain] = {
        "blocks": REGISTRY.create("domains", "blocks"),
        "blocks/metres": REGISTRY.create("domains", "blocks", fingers="metres"),
        "blocks/fixed": REGISTRY.create("domains", "blocks", robot_pose="fixed"),
        "two_rooms": REGISTRY.create("domains", "two_rooms"),
        "two_rooms/moving": REGISTRY.create("domains", "two_rooms", dial="moving"),
        "two_rooms/metres": REGISTRY.create("domains", "two_rooms", fingers="metres"),
        "two_rooms/authors": REGISTRY.create("domains", "two_rooms", controllers="authors"),
    }
    yield made
    for domain in made.values():
        domain.close()


def _robot(state: State) -> Object:
    (robot,) = [o for o in state.objects if o.name == "robot"]
    return robot


def _fingers(state: State) -> float:
    robot = _robot(state)
    return float(state[robot][robot.type.feature_index("fingers")])


def test_the_dial_stays_at_the_rooms_centre_unless_it_is_asked_to_move(
    built: dict[str, Domain],
) -> None:
    fixed, moving = built["two_rooms"], built["two_rooms/moving"]
    (x0, x1), (y0, y1) = tr.DIAL_REGION
    for split in ("demo", "explore", "test"):
        still = fixed.sample_tasks(split, 6, seed=4)
        moved = moving.sample_tasks(split, 6, seed=4)
        for a, b in zip(still, moved, strict=True):
            dial_a, dial_b = a.init[tr.DIAL_OBJ], b.init[tr.DIAL_OBJ]
            assert tuple(dial_a[:2]) == tr.DIAL_FIXED
            assert x0 <= dial_b[0] <= x1 and y0 <= dial_b[1] <= y1
            # the dial's position is all that differs: blocks, robot, level and goal agree
            assert dial_a[2] == dial_b[2]
            for obj in a.init.objects:
                if obj != tr.DIAL_OBJ:
                    assert np.array_equal(a.init[obj], b.init[obj])
            assert a.goal == b.goal
        assert len({tuple(t.init[tr.DIAL_OBJ][:2]) for t in moved}) == len(moved)


def test_the_fixed_dial_is_reached_and_turned_from_the_demonstrators_pose(
    built: dict[str, Domain],
) -> None:
    domain = built["two_rooms"]
    expert = domain.expert_interpretation()
    for task in domain.sample_tasks("test", 5, seed=2):
        robot, dial = tr.ROBOT_OBJ, tr.DIAL_OBJ
        state = task.init
        for action in domain.demonstrate(task):
            state = domain.simulate(state, action)
        assert expert[tr.NEXT_TO_DIAL](state, [(robot, dial)])[0]
        assert goal_holds(state, task.goal, expert)


@pytest.mark.parametrize("name", ["blocks", "two_rooms"])
def test_the_finger_feature_is_one_open_and_zero_closed_by_default(
    built: dict[str, Domain], name: str
) -> None:
    domain = built[name]
    gripper = next(p for p in domain.predicates if p.name == "GripperOpen")
    expert = domain.expert_interpretation()[gripper]
    seen = set()
    for task in domain.sample_tasks("explore", 3, seed=0):
        state = task.init
        assert _fingers(state) == 1.0
        for action in domain.demonstrate(task):
            state = domain.simulate(state, action)
            held = any(state[b][3] > 0.5 for b in state.objects_of(BLOCK))
            assert _fingers(state) == (0.0 if held else 1.0)
            assert bool(expert(state, [(_robot(state),)])[0]) is not held
            seen.add(_fingers(state))
    assert seen == {0.0, 1.0}


@pytest.mark.parametrize(("name", "metres"), [("blocks", "blocks/metres"),
                                              ("two_rooms", "two_rooms/metres")])  # fmt: skip
def test_the_finger_encoding_changes_the_feature_and_nothing_else(
    built: dict[str, Domain], name: str, metres: str
) -> None:
    """The same actions from the same task give the same blocks, robot pose and expert
    answers under both encodings; only the ``fingers`` number differs, 1 / 0 against the
    joint's 0.04 / 0.0237 m."""
    unit, joint = built[name], built[metres]
    to_metres = {1.0: FINGERS_OPEN, 0.0: FINGERS_CLOSED}
    for task_u, task_m in zip(
        unit.sample_tasks("explore", 3, seed=1),
        joint.sample_tasks("explore", 3, seed=1),
        strict=True,
    ):
        state_u, state_m = task_u.init, task_m.init
        assert task_u.goal == task_m.goal
        for action in [None, *joint.demonstrate(task_m)]:
            if action is not None:
                state_u, state_m = unit.simulate(state_u, action), joint.simulate(state_m, action)
            robot = _robot(state_u)
            column = robot.type.feature_index("fingers")
            for obj in state_u.objects:
                u, m = state_u[obj].copy(), state_m[obj].copy()
                if obj == robot:
                    assert m[column] == to_metres[u[column]]
                    u, m = np.delete(u, column), np.delete(m, column)
                assert np.array_equal(u, m)
            atoms_u = abstract(state_u, unit.predicates, unit.expert_interpretation())
            atoms_m = abstract(state_m, joint.predicates, joint.expert_interpretation())
            assert atoms_u == atoms_m


def test_blocks_robot_pose_is_the_grasp_point_by_default(built: dict[str, Domain]) -> None:
    """After a Pick the recorded pose is where the picked block rides; after a Stack or
    PutOnTable it is CARRY_Z over the spot the hand let go."""
    domain = built["blocks"]
    task = domain.sample_tasks("explore", 1, seed=5)[0]
    state = task.init
    assert np.array_equal(state[blocks_world.ROBOT_OBJ][:3], blocks_world.HOME)
    for action in domain.demonstrate(task):
        state = domain.simulate(state, action)
        pose = state[blocks_world.ROBOT_OBJ][:3]
        held = [b for b in state.objects_of(BLOCK) if state[b][3] > 0.5]
        if held:
            assert np.array_equal(pose, state[held[0]][:3])
        else:
            assert pose[2] == blocks_world.CARRY_Z
            assert any(
                np.allclose(pose[:2], state[b][:2], atol=1e-3) for b in state.objects_of(BLOCK)
            )


def test_a_fixed_robot_pose_stays_home_and_changes_nothing_else(built: dict[str, Domain]) -> None:
    """The same tasks, the same demonstrations and, action for action, the same blocks and
    expert answers as with the grasp point; only the robot's x, y, z stay at HOME. The
    demonstrations still solve their tasks."""
    grasp, fixed = built["blocks"], built["blocks/fixed"]
    robot = blocks_world.ROBOT_OBJ
    for split in ("explore", "test"):
        for task_g, task_f in zip(
            grasp.sample_tasks(split, 3, seed=3), fixed.sample_tasks(split, 3, seed=3), strict=True
        ):
            assert task_g.init.allclose(task_f.init) and task_g.goal == task_f.goal
            plan = fixed.demonstrate(task_f)
            assert plan == grasp.demonstrate(task_g)
            state_g, state_f = task_g.init, task_f.init
            for action in plan:
                state_g, state_f = grasp.simulate(state_g, action), fixed.simulate(state_f, action)
                assert np.array_equal(state_f[robot][:3], blocks_world.HOME)
                assert state_f[robot][3] == state_g[robot][3]
                for obj in state_g.objects_of(BLOCK):
                    assert np.array_equal(state_g[obj], state_f[obj])
                atoms_g = abstract(state_g, grasp.predicates, grasp.expert_interpretation())
                atoms_f = abstract(state_f, fixed.predicates, fixed.expert_interpretation())
                assert atoms_g == atoms_f
            assert goal_holds(state_f, task_f.goal, fixed.expert_interpretation())


def _after_demonstration(domain: Domain, task: Task) -> State:
    state = task.init
    for action in domain.demonstrate(task):
        state = domain.simulate(state, action)
    return state


def test_two_rooms_has_the_papers_six_controllers_unless_asked_for_the_authors_seven(
    built: dict[str, Domain],
) -> None:
    paper, authors = built["two_rooms"], built["two_rooms/authors"]
    assert paper.controllers == tr.CONTROLLERS and len(paper.controllers) == 6
    assert authors.controllers == (*tr.CONTROLLERS, tr.MOVE_BACK)
    assert [op.name for op in authors.reference_operators()] == [
        *(op.name for op in paper.reference_operators()),
        "MoveDialToTable",
    ]
    back = tr.MOVE_BACK.action([tr.ROBOT_OBJ, tr.DIAL_OBJ], [0.0, 0.0, 0.0])
    task_p = paper.sample_tasks("explore", 1, seed=3)[0]
    task_a = authors.sample_tasks("explore", 1, seed=3)[0]
    assert task_p.init.allclose(task_a.init) and task_p.goal == task_a.goal
    assert paper.demonstrate(task_p) == authors.demonstrate(task_a)
    with pytest.raises(ValueError, match="no controller 'MoveDialToTable'"):
        paper.simulate(_after_demonstration(paper, task_p), back)


def test_move_dial_to_table_takes_the_robot_back_to_the_table(built: dict[str, Domain]) -> None:
    """From next to the dial, with the reference sampler's parameters, the base is next to
    the table again, facing it, and a Pick works there; the blocks and the dial are as they
    were. Into the table, the move fails and changes nothing."""
    domain = built["two_rooms/authors"]
    expert = domain.expert_interpretation()
    (back,) = [op for op in domain.reference_operators() if op.name == "MoveDialToTable"]
    assert back.sampler is not None
    robot, dial = tr.ROBOT_OBJ, tr.DIAL_OBJ
    rng = np.random.default_rng(0)
    for task in domain.sample_tasks("explore", 3, seed=1):
        there = _after_demonstration(domain, task)
        assert expert[tr.NEXT_TO_DIAL](there, [(robot, dial)])[0]
        params = back.sampler(there, [robot, dial], rng)
        home = domain.simulate(there, tr.MOVE_BACK.action([robot, dial], list(params)))
        assert expert[tr.NEXT_TO_TABLE](home, [(robot,)])[0]
        assert not expert[tr.NEXT_TO_DIAL](home, [(robot, dial)])[0]
        assert np.allclose(home[robot][:3], tr.STATION + params)
        for obj in home.objects:
            if obj != robot:
                assert np.array_equal(home[obj], there[obj])
        clear = [b for b in home.objects_of(BLOCK) if home[b][4] > 0.5]
        picked = domain.simulate(home, tr.SYMBOLS.pick.action([robot, clear[0]], []))
        assert picked[clear[0]][3] == 1.0
        into_table = tr.MOVE_BACK.action([robot, dial], [tr.BACK_REACH, 0.0, 0.0])
        assert domain.simulate(there, into_table).allclose(there)


def test_the_way_back_is_learned_as_the_reference_operator_and_plans(
    built: dict[str, Domain],
) -> None:
    """Transitions of MoveDialToTable from next to the dial, with the hand empty after a
    demonstration and holding a block carried there, give its reference operator
    (min_data = 1); with it, a tower asked for after the light is set is planned and
    reached (back to the table, then the block actions), where the paper's six
    controllers leave no plan."""
    domain = built["two_rooms/authors"]
    expert = domain.expert_interpretation()
    ops = domain.reference_operators()
    back = ops[-1]
    assert back.sampler is not None
    robot, dial = tr.ROBOT_OBJ, tr.DIAL_OBJ
    rng = np.random.default_rng(1)
    transitions = []
    for task in domain.sample_tasks("explore", 3, seed=2):
        empty = _after_demonstration(domain, task)
        clear = [b for b in task.init.objects_of(BLOCK) if task.init[b][4] > 0.5]
        carrying = task.init
        for action in (
            tr.SYMBOLS.pick.action([robot, clear[0]], []),
            tr.MOVE.action([robot, dial], [0.0, -0.45, 0.0]),
        ):
            carrying = domain.simulate(carrying, action)
        assert carrying[clear[0]][3] == 1.0
        for there in (empty, carrying):
            params = back.sampler(there, [robot, dial], rng)
            action = tr.MOVE_BACK.action([robot, dial], list(params))
            transitions.append(Transition(there, action, domain.simulate(there, action)))
    parts = learn_operators(transitions, domain.predicates, expert, 1)
    assert equal_up_to_renaming([p.operator for p in parts], [back])

    task = domain.sample_tasks("explore", 1, seed=4)[0]
    there = _after_demonstration(domain, task)
    towers = (tower_goal([pile]) for pile in itertools.permutations(there.objects_of(BLOCK)))
    new_task = Task(there, next(t for t in towers if not goal_holds(there, t, expert)))
    for name, operators, solvable in (
        ("two_rooms", built["two_rooms"].reference_operators(), False),
        ("two_rooms/authors", ops, True),
    ):
        planner = BilevelPlanner(
            domain_name="two_rooms",
            types=domain.types,
            predicates=domain.predicates,
            operators=operators,
            interpretation=expert,
            simulate=built[name].simulate,
            planner=PyperplanPlanner(),
        )
        result = planner.plan(new_task, np.random.default_rng(0))
        assert result.solved is solvable, result.reason
    assert result.sketch[0].operator.name == "MoveDialToTable"
    state = there
    for action in result.actions:
        state = domain.simulate(state, action)
    assert goal_holds(state, new_task.goal, expert)


@pytest.mark.parametrize(
    "name",
    ["blocks/metres", "blocks/fixed", "two_rooms/moving", "two_rooms/metres", "two_rooms/authors"],
)
def test_each_departure_is_a_whole_domain(built: dict[str, Domain], name: str) -> None:
    check_domain(built[name])


def test_unknown_options_are_refused_with_the_choices() -> None:
    with pytest.raises(ValueError, match="fingers option 'inches'; choose one of unit, metres"):
        Blocks(fingers="inches")
    with pytest.raises(ValueError, match="dial option 'spinning'; choose one of fixed, moving"):
        TwoRooms(dial="spinning")
    with pytest.raises(ValueError, match="robot_pose option 'wrist'; choose one of grasp, fixed"):
        Blocks(robot_pose="wrist")
    with pytest.raises(ValueError, match="controllers option 'all'; choose one of paper, authors"):
        TwoRooms(controllers="all")
    assert list(FINGER_FEATURES) == ["unit", "metres"]
    assert finger_feature("unit").is_open(1.0) and not finger_feature("unit").is_open(0.0)
    assert finger_feature("metres").is_open(FINGERS_OPEN)
    assert not finger_feature("metres").is_open(FINGERS_CLOSED)
