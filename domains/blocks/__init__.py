"""Blocks: a Panda builds towers of blocks on a table, in PyBullet (the paper's appendix).

The domain takes two options, each a choice where the paper is silent (docs/deviations.md):

* ``fingers``: how the robot's ``fingers`` feature encodes the gripper, ``"unit"`` (1 open,
  0 closed; the default, as in the authors' code) or ``"metres"`` (the finger joint, 0.04
  or 0.0237); see :mod:`apl.domains.pybullet_world.tabletop`.
* ``robot_pose``: what the robot's ``x, y, z`` record, ``"grasp"`` (the default: the grasp
  point, which moves with every action) or ``"fixed"`` (HOME in every state, as the
  authors' robot pose never changes); see :mod:`.world`.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from apl.abstraction import Interpretation
from apl.domains.pybullet_world.domain import PyBulletDomain
from apl.domains.pybullet_world.tabletop import BLOCK, BLOCK_SIZE, finger_feature
from apl.domains.pybullet_world.towers import build_towers
from apl.operators import Operator
from apl.structs import Action, Controller, Predicate, Task, Type

from . import expert, reference, world
from .world import ROBOT, ROBOT_OBJ, SYMBOLS, BlocksWorld

#: the meanings of the block predicates in words, which Two Rooms shares
TABLETOP_MEANINGS = MappingProxyType(
    {
        "On": "block {0} rests directly on block {1}: neither is held, {0}'s centre is over "
        f"{{1}}'s top face and one block height ({BLOCK_SIZE * 100:g} cm) above {{1}}'s centre",
        "OnTable": "block {0} rests on the table: it is not held and its bottom is on the "
        "table top",
        "Clear": "block {0} is clear (clear=1): it is not held and no block rests on it",
        "Holding": "robot {0} holds block {1} in its gripper (held=1)",
        "GripperOpen": "robot {0}'s gripper is open (fingers nearer its open value, 1 by "
        "default, than its closed one)",
    }
)


class Blocks(PyBulletDomain):
    """The Blocks domain. One PyBullet client per instance (``gui=True`` shows it);
    ``fingers`` names the encoding of the robot's ``fingers`` feature (``"unit"`` or
    ``"metres"``), ``robot_pose`` what its ``x, y, z`` record (``"grasp"`` or
    ``"fixed"``)."""

    name = "blocks"
    horizon = 20
    predicate_meanings = TABLETOP_MEANINGS

    def __init__(self, gui: bool = False, fingers: str = "unit", robot_pose: str = "grasp") -> None:
        self.fingers = finger_feature(fingers)
        self.robot_pose = world.robot_pose(robot_pose)
        super().__init__(gui)

    def make_world(self, gui: bool) -> BlocksWorld:
        return BlocksWorld(gui=gui, fingers=self.fingers, pose=self.robot_pose)

    @property
    def types(self) -> tuple[Type, ...]:
        return (BLOCK, ROBOT)

    @property
    def predicates(self) -> tuple[Predicate, ...]:
        return SYMBOLS.predicates

    @property
    def controllers(self) -> tuple[Controller, ...]:
        return SYMBOLS.controllers

    def sample_task(self, split: str, rng: np.random.Generator) -> Task:
        while True:
            task = world.sample_task(split, rng, self.fingers)
            if self.demonstration(task)[1]:
                return task

    def demonstration(self, task: Task) -> tuple[list[Action], bool]:
        plan, _, ok = build_towers(SYMBOLS, self.simulate, task.init, task.goal, ROBOT_OBJ)
        return plan, ok

    def expert_interpretation(self) -> Interpretation:
        return expert.interpretation(self.fingers)

    def reference_operators(self) -> list[Operator]:
        return reference.operators()


__all__ = ["TABLETOP_MEANINGS", "Blocks"]
