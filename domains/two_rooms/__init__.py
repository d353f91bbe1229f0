"""Two Rooms: build a tower at the table, drive through a hallway and set a dial (PyBullet).

See :mod:`.world` for the layout and the choices made where the paper is silent.
"""

from __future__ import annotations

import numpy as np

from apl.abstraction import Interpretation, goal_holds
from apl.domains.pybullet_world.domain import PyBulletDomain
from apl.domains.pybullet_world.tabletop import BLOCK
from apl.domains.pybullet_world.towers import build_towers
from apl.operators import Operator
from apl.structs import Action, Controller, Predicate, Task, Type

from . import expert, reference, world
from .world import (
    CONTROLLERS,
    DIAL,
    LIGHT_OFF,
    LIGHT_ON,
    MOVE,
    PREDICATES,
    ROBOT,
    SYMBOLS,
    TURN_OFF,
    TURN_ON,
    TwoRoomsWorld,
)

#: the demonstrator parks the base this far south of the dial, facing it
_DEMO_MOVE = (0.0, -0.45, 0.0)
#: tasks take 4 to 8 actions (paper, section 5); longer ones are redrawn
MAX_PLAN = 8


class TwoRooms(PyBulletDomain):
    """The Two Rooms domain. One PyBullet client per instance (``gui=True`` shows it)."""

    name = "two_rooms"
    horizon = 8

    def make_world(self, gui: bool) -> TwoRoomsWorld:
        return TwoRoomsWorld(gui=gui)

    @property
    def types(self) -> tuple[Type, ...]:
        return (BLOCK, ROBOT, DIAL)

    @property
    def predicates(self) -> tuple[Predicate, ...]:
        return PREDICATES

    @property
    def controllers(self) -> tuple[Controller, ...]:
        return CONTROLLERS

    def sample_task(self, split: str, rng: np.random.Generator) -> Task:
        if split not in ("demo", "explore", "test"):
            raise ValueError(f"unknown task split {split!r}")
        while True:
            task = world.sample_task(rng)
            plan, ok = self.demonstration(task)
            if ok and len(plan) <= MAX_PLAN:
                return task

    def demonstration(self, task: Task) -> tuple[list[Action], bool]:
        """Script: build the tower at the table, then drive to the dial and set it."""
        (robot,) = task.init.objects_of(ROBOT)
        plan, state, ok = build_towers(SYMBOLS, self.simulate, task.init, task.goal, robot)
        if not ok:
            return plan, False
        interp = expert.interpretation()
        for atom in sorted(a for a in task.goal if a.predicate in (LIGHT_ON, LIGHT_OFF)):
            if goal_holds(state, [atom], interp):
                continue
            dial = atom.objects[0]
            turn = TURN_ON if atom.predicate == LIGHT_ON else TURN_OFF
            for action in (
                MOVE.action([robot, dial], _DEMO_MOVE),
                turn.action([robot, dial], [0.0, 0.0, 0.0]),
            ):
                plan.append(action)
                state = self.simulate(state, action)
        return plan, goal_holds(state, task.goal, interp)

    def expert_interpretation(self) -> Interpretation:
        return expert.interpretation()

    def reference_operators(self) -> list[Operator]:
        return reference.operators()


__all__ = ["TwoRooms"]
