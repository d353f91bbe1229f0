"""Pictures a person can read: every object named next to it in each domain's image, the
goal in a caption beneath, a plan's steps spelled as operators with their parameters, the
last frame saying whether the goal is reached, and Two Rooms' close view following the
robot to the dial."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from reliability_support import apl_here

from apl.domain import Domain
from apl.domains.pickplace1d.world import BLOCK, ROBOT_OBJ
from apl.domains.pybullet_world.render import plan_states
from apl.domains.pybullet_world.tabletop import BLOCK as BLOCKS
from apl.pictures import captioned, goal_status, goal_text, picture, plan_captions, step_text
from apl.registry import Registry

NAMES = ("pickplace1d", "blocks", "two_rooms")


@pytest.fixture(scope="module")
def domains() -> Iterator[dict[str, Domain]]:
    registry = Registry.discover(use_env=False)
    made = {name: registry.create("domains", name) for name in NAMES}
    yield made
    for domain in made.values():
        domain.close()


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The (row, column) of each pixel where two images of one size differ."""
    assert a.shape == b.shape
    return np.argwhere(np.any(a != b, axis=2))


@pytest.mark.parametrize("name", NAMES)
def test_every_object_is_named_in_the_picture(domains: dict[str, Domain], name: str) -> None:
    """Marking one object's name (as a query marks an atom's arguments) changes a small
    patch of the picture: each object of the task has its name drawn."""
    domain = domains[name]
    state = domain.sample_tasks("test", 1, 0)[0].init
    plain = picture(domain, state)
    assert np.array_equal(plain, domain.render(state))  # no caption: the domain's image
    for obj in state.objects:
        changed = _changed(picture(domain, state, highlight=[obj]), plain)
        assert len(changed), f"{obj} has no name in {name}'s picture"
        assert len(changed) < 0.02 * plain.shape[0] * plain.shape[1]


def test_a_blocks_name_stands_next_to_it(domains: dict[str, Domain]) -> None:
    """In PickPlace1D, whose blocks stand apart along the table, each block's marked name
    lies nearer its own block than any other, left to right."""
    domain = domains["pickplace1d"]
    state = domain.sample_tasks("test", 1, 0)[0].init
    plain = picture(domain, state)
    blocks = state.objects_of(BLOCK)
    for block in blocks:
        columns = _changed(picture(domain, state, highlight=[block]), plain)[:, 1]
        at = columns.mean() / plain.shape[1]
        assert min(blocks, key=lambda b: abs(state[b][0] - at)) == block


def test_a_query_picture_carries_its_caption_beneath(domains: dict[str, Domain]) -> None:
    domain = domains["pickplace1d"]
    state = domain.sample_tasks("test", 1, 0)[0].init
    image = domain.render(state)
    asked = picture(domain, state, "Is Covers(b0, t0) true?", state.objects[:2])
    height = image.shape[0]
    assert asked.shape[0] > height and asked.shape[1] == image.shape[1]
    band = asked[height:]
    assert band.min() < 100 and (band == 255).mean() > 0.8  # dark text on white
    blank = captioned([image], [""])[0]
    assert not np.array_equal(asked[height:], blank[height:])


@pytest.mark.parametrize("name", NAMES)
def test_captions_name_the_goal_and_say_whether_it_is_reached(
    domains: dict[str, Domain], name: str
) -> None:
    domain = domains[name]
    task = domain.sample_tasks("test", 1, 0)[0]
    expert = domain.expert_interpretation()
    for atom in task.goal:
        assert repr(atom) in goal_text(task.goal)
        assert all(o.name in goal_text(task.goal) for o in atom.objects)
    assert goal_status(task.init, task.goal, expert).startswith("goal not reached: missing ")
    demo = domain.demonstrate(task)
    states = plan_states(domain, task.init, demo)
    assert goal_status(states[-1], task.goal, expert) == "goal reached"
    steps = [step_text(i, len(demo), a) for i, a in enumerate(demo, 1)]
    captions = plan_captions("task 0: initial state", task.goal, steps, "goal reached")
    assert len(captions) == len(states)
    assert all(goal_text(task.goal) in c for c in captions)
    assert captions[-1].endswith("\ngoal reached") and "goal reached" not in captions[-2]


def test_a_step_is_spelled_as_its_operator_and_parameters(domains: dict[str, Domain]) -> None:
    pickplace, blocks = domains["pickplace1d"], domains["blocks"]
    state = pickplace.sample_tasks("test", 1, 0)[0].init
    action = pickplace.controller("PickPlace").action([], [0.0348])
    assert step_text(1, 3, action) == "step 1/3: PickPlace, params 0.035"
    place = next(op for op in pickplace.reference_operators() if op.name == "Place")
    b0, t1 = (next(o for o in state.objects if o.name == n) for n in ("b0", "t1"))
    op = place.ground([ROBOT_OBJ, b0, t1])
    assert step_text(2, 3, action, op) == "step 2/3: Place(rob, b0, t1), params 0.035"
    stacked = blocks.sample_tasks("test", 1, 0)[0].init
    robot, block = stacked.objects_of(blocks.type("robot"))[0], stacked.objects_of(BLOCKS)[0]
    pick = blocks.controller("Pick").action([robot, block], [])
    assert step_text(3, 3, pick) == f"step 3/3: Pick(robot, {block})"


def test_two_rooms_close_view_follows_the_robot_to_the_dial(domains: dict[str, Domain]) -> None:
    """Once the robot has moved to the dial, the right-hand view shows the dial (its name
    is drawn there), where a view kept on the table would not."""
    domain = domains["two_rooms"]
    task = domain.sample_tasks("test", 1, 0)[0]
    demo = domain.demonstrate(task)
    moved = next(i for i, a in enumerate(demo, 1) if a.controller.name == "MoveTableToDial")
    state = plan_states(domain, task.init, demo[:moved])[-1]
    (dial,) = [o for o in state.objects if o.type.name == "dial"]
    plain = picture(domain, state)
    columns = _changed(picture(domain, state, highlight=[dial]), plain)[:, 1]
    half = plain.shape[1] // 2
    assert (columns < half).any() and (columns >= half).any()  # both views name the dial


def test_render_captions_every_frame_and_ends_with_the_goal(tmp_path: Path) -> None:
    """``apl render``: the PNG has a caption band under the 240-pixel frame; every GIF frame
    has one, and the last one's holds one more line (the goal reached)."""
    png, gif = tmp_path / "s.png", tmp_path / "d.gif"
    result = apl_here(
        "render", "--domain", "pickplace1d", "--task", "2", "--out", png, "--video", gif
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    with Image.open(png) as image:
        band = np.asarray(image.convert("L"))[240:]
    assert band.size and band.min() < 100
    with Image.open(gif) as animation:
        frames = []
        for k in range(getattr(animation, "n_frames", 1)):
            animation.seek(k)
            frames.append(np.asarray(animation.convert("L"))[240:])
    inked = [int((f.min(axis=1) < 100).nonzero()[0].max()) for f in frames]  # last text row
    assert len(frames) >= 2 and inked[-1] > max(inked[:-1])
