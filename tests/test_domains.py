"""Every registered domain passes check_domain; Blocks and Two Rooms behave physically.

The PyBullet domains are built once per module (a client each); the subprocess test starts
fresh interpreters to show that a transition does not depend on the process it runs in.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from apl.abstraction import Interpretation, abstract, goal_holds
from apl.domain import Domain
from apl.domains.blocks import Blocks
from apl.domains.blocks.world import ROBOT_OBJ, SYMBOLS, TABLE
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pybullet_world.render import plan_frames, save_gif, save_png
from apl.domains.pybullet_world.tabletop import BLOCK, BLOCK_SIZE
from apl.domains.two_rooms import TwoRooms
from apl.domains.two_rooms import world as tr
from apl.registry import Registry
from apl.structs import Action, Object, State
from apl.testing import check_domain

REGISTRY = Registry.discover(use_env=False)
DOMAINS = REGISTRY.names("domains")


@pytest.fixture(scope="module")
def domains() -> Iterator[dict[str, Domain]]:
    made = {name: REGISTRY.create("domains", name) for name in DOMAINS}
    yield made
    for domain in made.values():
        domain.close()


@pytest.fixture(scope="module")
def blocks(domains: dict[str, Domain]) -> Blocks:
    domain = domains["blocks"]
    assert isinstance(domain, Blocks)
    return domain


@pytest.fixture(scope="module")
def two_rooms(domains: dict[str, Domain]) -> TwoRooms:
    domain = domains["two_rooms"]
    assert isinstance(domain, TwoRooms)
    return domain


def run(domain: Domain, state: State, actions: list[Action]) -> State:
    for action in actions:
        state = domain.simulate(state, action)
    return state


# -- conformance ---------------------------------------------------------------------------


@pytest.mark.parametrize("name", DOMAINS)
def test_check_domain(domains: dict[str, Domain], name: str) -> None:
    check_domain(domains[name])


class _Forgetful(PickPlace1D):
    """PickPlace1D with its expert missing a predicate."""

    def expert_interpretation(self) -> Interpretation:
        interp = dict(super().expert_interpretation())
        interp.pop(next(iter(interp)))
        return interp


class _Lax(PickPlace1D):
    """PickPlace1D that clips parameters instead of refusing them."""

    def simulate(self, state: State, action: Action) -> State:
        params = tuple(float(np.clip(x, 0.0, 1.0)) for x in action.params[:1])
        return super().simulate(state, Action(action.controller, action.objects, params))


class _Noisy(PickPlace1D):
    """PickPlace1D whose transitions drift with every call."""

    calls = 0

    def simulate(self, state: State, action: Action) -> State:
        nxt = super().simulate(state, action)
        self.calls += 1
        nxt[nxt.objects[0]][0] += 1e-6 * self.calls
        return nxt


@pytest.mark.parametrize(
    ("domain", "subcheck"),
    [(_Forgetful(), "expert"), (_Lax(), "bounds"), (_Noisy(), "deterministic")],
)
def test_check_domain_names_what_is_broken(domain: Domain, subcheck: str) -> None:
    with pytest.raises(AssertionError, match=rf"check_domain\[{subcheck}\]"):
        check_domain(domain)


@pytest.mark.parametrize("name", DOMAINS)
def test_the_50_demonstrations_reach_their_goals(domains: dict[str, Domain], name: str) -> None:
    domain = domains[name]
    expert = domain.expert_interpretation()
    for task in domain.sample_tasks("demo", 50, seed=0):
        assert goal_holds(run(domain, task.init, domain.demonstrate(task)), task.goal, expert)


def test_task_sizes_follow_the_paper(blocks: Blocks, two_rooms: TwoRooms) -> None:
    for split, sizes in (("demo", {3, 4}), ("explore", {3, 4}), ("test", {5, 6})):
        tasks = blocks.sample_tasks(split, 10, seed=1)
        assert {len(t.init.objects_of(BLOCK)) for t in tasks} <= sizes
    lengths = [len(blocks.demonstrate(t)) for t in blocks.sample_tasks("test", 10, seed=1)]
    assert all(2 <= n <= 20 for n in lengths)
    for task in two_rooms.sample_tasks("test", 10, seed=1):
        assert len(task.init.objects_of(BLOCK)) == 3
        assert 4 <= len(two_rooms.demonstrate(task)) <= 8
        lights = [a for a in task.goal if a.predicate in (tr.LIGHT_ON, tr.LIGHT_OFF)]
        assert len(lights) == 1
        assert not goal_holds(task.init, lights, two_rooms.expert_interpretation())


# -- determinism in fresh processes -----------------------------------------------------------

#: a demonstration, then random put-downs (some onto other blocks, which may fall)
_CHILD = """
import json, sys
import numpy as np
from apl.registry import Registry
domain = Registry.discover(use_env=False).create("domains", sys.argv[1])
task = domain.sample_tasks("test", 1, seed=4)[0]
actions = domain.demonstrate(task)[:6]
robot = next(o for o in task.init.objects if o.name == "robot")
rng = np.random.default_rng(0)
for block in task.init.objects_of(domain.type("block")):
    actions.append(domain.controller("Pick").action([robot, block], []))
    actions.append(domain.controller("PutOnTable").action([robot], rng.uniform(0, 1, 2).tolist()))
state, out = task.init, []
for action in actions:
    state = domain.simulate(state, action)
    out.append(state.to_json())
print(json.dumps(out))
"""


@pytest.mark.parametrize("name", ["blocks", "two_rooms"])
def test_transitions_match_in_two_fresh_processes(name: str) -> None:
    outputs = [
        subprocess.run(
            [sys.executable, "-c", _CHILD, name], capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    ]
    first, second = (json.loads(o) for o in outputs)
    assert len(first) == len(second) > 6
    for a, b in zip(first, second, strict=True):
        assert a.keys() == b.keys()
        assert all(np.max(np.abs(np.subtract(a[k], b[k]))) <= 1e-9 for k in a)


# -- physics ------------------------------------------------------------------------------------


def _two_table_blocks(domain: Blocks) -> tuple[State, Object, Object]:
    """A state holding a block ``a`` with another block ``b`` clear on the table."""
    expert = domain.expert_interpretation()
    for task in domain.sample_tasks("test", 20, seed=2):
        s = task.init
        on_table = [b for b in s.objects_of(BLOCK) if expert[SYMBOLS.on_table](s, [(b,)])[0]]
        clear = [b for b in on_table if s[b][4] > 0.5]
        if len(clear) >= 2:
            a, b = clear[:2]
            held = domain.simulate(s, SYMBOLS.pick.action([ROBOT_OBJ, a], []))
            assert held[a][3] == 1.0
            return held, a, b
    raise AssertionError("no task with two clear blocks on the table")


@pytest.mark.parametrize(("offset", "lands"), [(0.3, False), (0.75, False), (1.05, True)])
def test_a_block_is_put_on_the_table_or_not_at_all(
    blocks: Blocks, offset: float, lands: bool
) -> None:
    """PutOnTable over (part of) another block fails and changes nothing; clear of it, the
    block lands on the table, upright, and the other block is untouched."""
    state, a, b = _two_table_blocks(blocks)
    inwards = 1.0 if state[b][0] < np.mean(TABLE.x_range) else -1.0  # keep the spot on the table
    spot = TABLE.to_unit(state[b][0] + inwards * offset * BLOCK_SIZE, state[b][1])
    after = blocks.simulate(state, SYMBOLS.put_on_table.action([ROBOT_OBJ], spot))
    if not lands:
        assert after.allclose(state)
        return
    assert bool(blocks.expert_interpretation()[SYMBOLS.on_table](after, [(a,)])[0])
    assert np.allclose(after[b], state[b])


def test_blocked_grasps_and_stacks_do_nothing(blocks: Blocks) -> None:
    expert = blocks.expert_interpretation()
    for task in blocks.sample_tasks("test", 20, seed=5):
        s = task.init
        atoms = abstract(s, blocks.predicates, expert)
        stacked = [a.objects for a in atoms if a.predicate == SYMBOLS.on]
        stacked = [(u, lo) for u, lo in stacked if SYMBOLS.clear(u) in atoms]
        if stacked:
            break
    upper, lower = stacked[0]
    # the hand cannot reach a block with another on top of it
    assert blocks.simulate(s, SYMBOLS.pick.action([ROBOT_OBJ, lower], [])).allclose(s)
    held = blocks.simulate(s, SYMBOLS.pick.action([ROBOT_OBJ, upper], []))
    assert not held.allclose(s)
    # nor pick a second block, nor stack onto the block it holds
    other = next(b for b in s.objects_of(BLOCK) if b not in (upper, lower) and s[b][4] > 0.5)
    assert blocks.simulate(held, SYMBOLS.pick.action([ROBOT_OBJ, other], [])).allclose(held)
    assert blocks.simulate(held, SYMBOLS.stack.action([ROBOT_OBJ, upper], [])).allclose(held)


def test_two_rooms_moves_and_turns_only_where_it_can(two_rooms: TwoRooms) -> None:
    task = two_rooms.sample_tasks("test", 1, seed=3)[0]
    s, robot, dial = task.init, tr.ROBOT_OBJ, tr.DIAL_OBJ
    expert = two_rooms.expert_interpretation()
    # the dial is out of the arm's reach from the table
    assert two_rooms.simulate(s, tr.TURN_ON.action([robot, dial], [0, 0, 0])).allclose(s)
    # a pose inside the dial's pedestal, or out of the dial room, is refused
    assert two_rooms.simulate(s, tr.MOVE.action([robot, dial], [0.0, 0.0, 0.0])).allclose(s)
    assert two_rooms.simulate(s, tr.MOVE.action([robot, dial], [0.0, 1.0, 0.0])).allclose(s)
    there = two_rooms.simulate(s, tr.MOVE.action([robot, dial], [0.0, -0.45, 0.0]))
    assert expert[tr.NEXT_TO_DIAL](there, [(robot, dial)])[0]
    assert not expert[tr.NEXT_TO_TABLE](there, [(robot,)])[0]
    # a hand 8 cm off the knob does not turn it; on the knob it does
    assert two_rooms.simulate(there, tr.TURN_ON.action([robot, dial], [0.08, 0, 0])).allclose(there)
    assert two_rooms.simulate(there, tr.TURN_ON.action([robot, dial], [0, 0, 0]))[dial][2] == 1.0
    assert two_rooms.simulate(there, tr.TURN_OFF.action([robot, dial], [0, 0, 0]))[dial][2] == 0.0
    # at the dial the table is out of reach
    block = s.objects_of(BLOCK)[0]
    assert two_rooms.simulate(there, tr.SYMBOLS.pick.action([robot, block], [])).allclose(there)


def test_the_arms_span_refuses_only_targets_inverse_kinematics_cannot_reach() -> None:
    """Panda.reach refuses a target beyond the arm's span without running inverse
    kinematics; over targets from 0.3 to 1.5 m from the shoulder, some reached and some
    beyond the span, its answer is the one inverse kinematics gives with no span check."""
    world = tr.TwoRoomsWorld()
    try:
        panda, rng = world.panda, np.random.default_rng(0)
        shoulder, span = panda._shoulder.copy(), panda._span
        targets = []
        for _ in range(150):
            direction = rng.normal(size=3)
            direction[2] = -abs(direction[2])  # below the shoulder, where the hand works
            distance = rng.uniform(0.3, 1.5)
            targets.append((shoulder + distance * direction / np.linalg.norm(direction), distance))
        yaws = rng.uniform(-np.pi, np.pi, size=len(targets))
        checked = [panda.reach(t, yaw) for (t, _), yaw in zip(targets, yaws, strict=True)]
        panda._span = np.inf
        unchecked = [panda.reach(t, yaw) for (t, _), yaw in zip(targets, yaws, strict=True)]
        assert checked == unchecked
        assert any(checked)
        assert any(d > span + 0.01 for _, d in targets)
    finally:
        world.close()


# -- bad input ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["blocks", "two_rooms"])
def test_bad_input_gets_a_clear_error(domains: dict[str, Domain], name: str) -> None:
    domain = domains[name]
    task = domain.sample_tasks("demo", 1, seed=0)[0]
    data = domain.task_to_json(task)
    missing = json.loads(json.dumps(data))
    del missing["init"]["b0"]
    with pytest.raises(ValueError, match=r"missing object.*b0"):
        domain.task_from_json(missing)
    short = json.loads(json.dumps(data))
    short["init"]["b1"] = short["init"]["b1"][:4]
    with pytest.raises(ValueError, match=r"b1.*needs 5 features \(x, y, z, held, clear\)"):
        domain.task_from_json(short)
    put = domain.controller("PutOnTable")
    robot = next(o for o in task.init.objects if o.name == "robot")
    with pytest.raises(ValueError, match=r"PutOnTable: parameter 1 = 1.5 is outside \[0.0, 1.0\]"):
        put.action([robot], [0.5, 1.5])
    bad = Action(put, (robot,), (0.5, -0.2))  # built directly: simulate must check it
    with pytest.raises(ValueError, match=r"parameter 1 = -0\.2 is outside"):
        domain.simulate(task.init, bad)
    stranger = Object("b9", BLOCK)
    with pytest.raises(ValueError, match="names b9, which the state lacks"):
        domain.simulate(task.init, domain.controller("Pick").action([robot, stranger], []))
    two_held = task.init.copy()
    for b in two_held.objects_of(BLOCK)[:2]:
        two_held[b][3] = 1.0
    with pytest.raises(ValueError, match="holds more than one block"):
        domain.simulate(two_held, put.action([robot], [0.5, 0.5]))


# -- rendering ------------------------------------------------------------------------------


@pytest.mark.parametrize("name", DOMAINS)
def test_plans_render_as_png_and_gif(domains: dict[str, Domain], name: str, tmp_path: Path) -> None:
    domain = domains[name]
    task = domain.sample_tasks("test", 1, seed=0)[0]
    frames = plan_frames(domain, task.init, domain.demonstrate(task)[:3])
    assert all(f.dtype == np.uint8 and f.ndim == 3 and f.shape[2] == 3 for f in frames)
    assert frames[0].std() > 10  # not a blank image
    save_png(frames[0], tmp_path / "init.png")
    save_gif(frames, tmp_path / "plan.gif")
    with Image.open(tmp_path / "plan.gif") as gif:
        assert getattr(gif, "n_frames", 1) == len(frames)
    assert Image.open(tmp_path / "init.png").size == frames[0].shape[1::-1]


def test_state_allclose_is_numpys_allclose_per_object(two_rooms: TwoRooms) -> None:
    """``State.allclose`` compares the concatenated features in one go; it must say what
    ``np.allclose(rtol=0)`` says object by object, infinities and NaN included."""
    state = two_rooms.sample_tasks("test", 1, seed=0)[0].init
    rng = np.random.default_rng(0)
    first = state.objects[0]
    for change in (0.0, 1e-10, 1e-9, 2e-9, 1e-3, np.inf, -np.inf, np.nan):
        for same_inf in (False, True):
            a, b = state.copy(), state.copy()
            obj = state.objects[int(rng.integers(len(state.objects)))]
            b._data[obj] = b[obj] + change
            if same_inf:
                a._data[first] = a[first] + np.inf
                b._data[first] = b[first] + np.inf
            want = all(np.allclose(a[o], b[o], atol=1e-9, rtol=0) for o in state.objects)
            assert a.allclose(b) == want, (change, same_inf)
