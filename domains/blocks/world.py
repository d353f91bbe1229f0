"""Blocks' objects, PyBullet world and task sampler.

A Panda stands at the world origin, facing +x, at the height of a table whose top is z = 0.
Blocks (4.5 cm cubes) are put within the work area x in [0.35, 0.65], y in [-0.25, 0.25];
``PutOnTable(u, v)`` maps its normalised pose onto that rectangle. The robot's features are
a pose ``x, y, z`` and ``fingers``, the gripper as the world's
:class:`~apl.domains.pybullet_world.tabletop.FingerFeature` encodes it (1 open, 0 closed by
default; the joint value in metres as an option). After every controller the hand waits
CARRY_Z high over the spot it worked at, above any tower of six.

The recorded pose is the world's :class:`RobotPose`, chosen where the paper ("x/y/z end
effector pose") leaves it open:

* ``grasp`` (the default): the commanded grasp point, which moves with every action;
* ``fixed`` (the authors' code, whose robot pose never changes): HOME in every state. The
  arm still moves as under ``grasp``; the world takes the hand to be at the held block
  (a held block rides at the grasp point) or, with the hand empty, at HOME, which no
  controller depends on (each one reaches its targets from the same rest configuration).

Tasks: demonstration and exploration tasks have 3 or 4 blocks, evaluation tasks 5 or 6,
all starting in random piles with the hand empty over the table's centre; the goal is a
random set of towers, redrawn until the initial state does not satisfy it. The scripted
demonstrator must solve a task (in the physics) for it to be handed out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from apl.abstraction import goal_holds
from apl.domains.pybullet_world import Panda, Scene, TabletopArm
from apl.domains.pybullet_world.scene import NAME_ABOVE_HAND, Camera, Label
from apl.domains.pybullet_world.tabletop import (
    BLOCK,
    BLOCK_HALF,
    UNIT_FINGERS,
    FingerFeature,
    Table,
    TabletopSymbols,
    block_features,
    check_action,
    pile_positions,
    sample_piles,
    tower_goal,
)
from apl.structs import Action, Array, Object, State, Task, Type

ROBOT = Type("robot", ("x", "y", "z", "fingers"))
TABLE = Table(x_range=(0.35, 0.65), y_range=(-0.25, 0.25), top=0.0)
SYMBOLS = TabletopSymbols(ROBOT, TABLE)
CARRY_Z = 0.35
HOME = np.array([0.5, 0.0, CARRY_Z])
ROBOT_OBJ = Object("robot", ROBOT)
#: blocks per task, by split
BLOCK_COUNTS = {"demo": (3, 4), "explore": (3, 4), "test": (5, 6)}
#: chance that a block starts a new pile, in initial states and in goals
P_NEW_PILE = {"init": 0.5, "goal": 0.3}


def block_objects(n: int) -> list[Object]:
    return [Object(f"b{i}", BLOCK) for i in range(n)]


#: the values of the ``robot_pose`` option, default first
ROBOT_POSES = ("grasp", "fixed")


@dataclass(frozen=True)
class RobotPose:
    """What a state records as the robot's ``x, y, z``: the grasp point the last controller
    commanded (``fixed`` False), or HOME in every state (``fixed`` True)."""

    fixed: bool

    def recorded(self, hand: Array) -> Array:
        """The pose a state records when the hand is at ``hand``."""
        return HOME.copy() if self.fixed else np.asarray(hand, dtype=float)

    def hand(self, state: State, robot: Object) -> Array:
        """Where the hand is in ``state``: its recorded pose, or, when the pose is fixed, the
        held block's centre (where a picked block rides) or HOME with the hand empty."""
        if not self.fixed:
            return np.asarray(state[robot][:3], dtype=float)
        held = [b for b in state.objects_of(BLOCK) if state[b][3] > 0.5]
        return np.asarray(state[held[0]][:3], dtype=float) if held else HOME.copy()


GRASP_POSE = RobotPose(fixed=False)


def robot_pose(name: str) -> RobotPose:
    """The :class:`RobotPose` called ``name``; a ValueError names the choices."""
    if name not in ROBOT_POSES:
        raise ValueError(
            f"unknown robot_pose option {name!r}; choose one of {', '.join(ROBOT_POSES)}"
        )
    return RobotPose(fixed=name == "fixed")


class BlocksWorld:
    """The PyBullet scene of one Blocks instance: table, Panda and a pool of blocks; states
    it reads back carry the gripper as ``fingers`` encodes it and the robot's pose as
    ``pose`` records it."""

    def __init__(
        self,
        gui: bool = False,
        fingers: FingerFeature = UNIT_FINGERS,
        pose: RobotPose = GRASP_POSE,
    ) -> None:
        self.finger_feature = fingers
        self.robot_pose = pose
        self.scene = Scene(BLOCK_HALF, gui=gui)
        self.scene.add_box([0.4, 0.5, 0.05], [0.55, 0.0, TABLE.top - 0.05], [0.62, 0.46, 0.32, 1])
        self.scene.add_box([0.12, 0.12, 0.3], [0.0, 0.0, TABLE.top - 0.3], [0.3, 0.3, 0.33, 1])
        # a floor, so that a block knocked off the table comes to rest (out of reach)
        self.scene.add_box([1.5, 1.5, 0.01], [0.5, 0.0, TABLE.top - 0.61], [0.85, 0.85, 0.8, 1])
        self.panda = Panda(self.scene, (0.0, 0.0, TABLE.top))
        self.arm = TabletopArm(
            self.scene, self.panda, TABLE, lambda at: np.array([at[0], at[1], CARRY_Z])
        )

    def load(self, state: State) -> list[Object]:
        """Load ``state`` into the scene; return its blocks in scene order."""
        robots = state.objects_of(ROBOT)
        if len(robots) != 1:
            raise ValueError(f"a Blocks state needs exactly one robot, got {len(robots)}")
        return self.arm.load_state(state, self.robot_pose.hand(state, robots[0]))

    def read(self, state: State, blocks: list[Object]) -> State:
        """The state as the scene now has it (objects and their order taken from ``state``)."""
        new = state.copy()
        self.arm.write_blocks(new, blocks)
        (robot,) = state.objects_of(ROBOT)
        pose = self.robot_pose.recorded(self.arm.hand)
        new[robot][:] = [*pose, self.finger_feature.value(self.arm.held is None)]
        return new

    def simulate(self, state: State, action: Action) -> State:
        check_action("Blocks", SYMBOLS.controllers, state, action)
        blocks = self.load(state)
        ok = self.arm.execute(SYMBOLS, action, blocks)
        return self.read(state, blocks) if ok else state.copy()

    def roundtrip(self, state: State) -> State:
        """Load ``state`` and read it straight back: equal to ``state`` if the world holds it."""
        blocks = self.load(state)
        if not self.arm.pose():
            raise ValueError(f"the hand position {self.arm.hand} is out of reach")
        return self.read(state, blocks)

    def render(self, state: State, size: tuple[int, int] = (480, 360)) -> np.ndarray:
        """The table and arm from the front left, each block's name to its right and the
        robot's above the hand."""
        blocks = self.load(state)
        self.arm.pose()
        labels = [
            *self.scene.block_labels(blocks),
            Label(state.objects_of(ROBOT)[0].name, self.arm.hand + NAME_ABOVE_HAND),
        ]
        return self.scene.image(Camera([0.45, 0.0, 0.12], 1.0, 55.0, -30.0, size), labels)

    def close(self) -> None:
        self.scene.close()


def sample_state(
    n_blocks: int, rng: np.random.Generator, fingers: FingerFeature = UNIT_FINGERS
) -> State:
    """Random piles with the hand empty and open at HOME."""
    blocks = block_objects(n_blocks)
    while True:
        piles = sample_piles(blocks, rng, P_NEW_PILE["init"])
        positions = pile_positions(piles, TABLE, rng)
        if positions is not None:
            break
    data: dict[Object, Array] = dict(
        zip(blocks, block_features([positions[b] for b in blocks], None), strict=True)
    )
    data[ROBOT_OBJ] = np.array([*HOME, fingers.open])
    return State(data)


def sample_task(
    split: str, rng: np.random.Generator, fingers: FingerFeature = UNIT_FINGERS
) -> Task:
    """A task of ``split``: random piles, and random towers as the goal (not yet holding)."""
    if split not in BLOCK_COUNTS:
        raise ValueError(f"unknown task split {split!r}; choose one of {', '.join(BLOCK_COUNTS)}")
    n_blocks = int(rng.choice(BLOCK_COUNTS[split]))
    state = sample_state(n_blocks, rng, fingers)
    interpretation = SYMBOLS.interpretation(fingers)
    while True:
        goal = tower_goal(sample_piles(state.objects_of(BLOCK), rng, P_NEW_PILE["goal"]))
        if goal and not goal_holds(state, goal, interpretation):
            return Task(state, goal)
