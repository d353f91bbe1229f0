"""Two Rooms: build a tower at the table, drive through a hallway and set a dial (PyBullet).

See :mod:`.world` for the layout and the choices made where the paper is silent. The
domain takes two options, each a choice where the paper is silent (docs/deviations.md):

* ``dial``: ``"fixed"`` (the default, as in the authors' code) keeps the dial at the dial
  room's centre in every task; ``"moving"`` draws its position per task.
* ``fingers``: ``"unit"`` (the default, as in the authors' code) writes the gripper as 1
  open, 0 closed; ``"metres"`` as the finger joint, 0.04 or 0.0237.
* ``controllers``: ``"paper"`` (the default) gives the paper's six controllers;
  ``"authors"`` adds the authors' seventh, ``MoveDialToTable``, the way back from the dial
  room, with its reference operator. The demonstrator never needs it.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from apl.abstraction import Interpretation, goal_holds
from apl.domains.blocks import TABLETOP_MEANINGS
from apl.domains.pybullet_world.domain import PyBulletDomain
from apl.domains.pybullet_world.tabletop import BLOCK, finger_feature
from apl.domains.pybullet_world.towers import build_towers
from apl.operators import Operator
from apl.structs import Action, Controller, Predicate, Task, Type

from . import expert, reference, world
from .expert import DIAL_AHEAD, DIAL_SIDE, TABLE_HEADING, TABLE_REACH
from .world import (
    DIAL,
    LIGHT_OFF,
    LIGHT_ON,
    LIGHT_THRESHOLD,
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
#: the values of the ``dial`` option, default first
DIAL_OPTIONS = ("fixed", "moving")


class TwoRooms(PyBulletDomain):
    """The Two Rooms domain. One PyBullet client per instance (``gui=True`` shows it);
    ``dial`` says whether the dial stays put (``"fixed"``) or moves between tasks
    (``"moving"``), ``fingers`` names the encoding of the robot's ``fingers`` feature
    (``"unit"`` or ``"metres"``), ``controllers`` the paper's six (``"paper"``) or the
    authors' seven (``"authors"``)."""

    name = "two_rooms"
    horizon = 8
    predicate_meanings = MappingProxyType(
        {
            **TABLETOP_MEANINGS,
            "NextToTable": f"robot {{0}}'s base is at the table's station (within "
            f"{TABLE_REACH:g} m and {TABLE_HEADING:g} rad), where its arm reaches the table",
            "NextToDial": f"dial {{1}} is in robot {{0}}'s reach: {DIAL_AHEAD[0]:g} to "
            f"{DIAL_AHEAD[1]:g} m ahead of the base and at most {DIAL_SIDE:g} m to its side",
            "LightOn": f"dial {{0}}'s level is at least {LIGHT_THRESHOLD:g}: its light is on",
            "LightOff": f"dial {{0}}'s level is below {LIGHT_THRESHOLD:g}: its light is off",
        }
    )

    def __init__(
        self,
        gui: bool = False,
        dial: str = "fixed",
        fingers: str = "unit",
        controllers: str = "paper",
    ) -> None:
        if dial not in DIAL_OPTIONS:
            choices = ", ".join(DIAL_OPTIONS)
            raise ValueError(f"unknown dial option {dial!r}; choose one of {choices}")
        self.moving_dial = dial == "moving"
        self.fingers = finger_feature(fingers)
        self._controllers = world.controller_set(controllers)
        super().__init__(gui)

    def make_world(self, gui: bool) -> TwoRoomsWorld:
        return TwoRoomsWorld(gui=gui, fingers=self.fingers, controllers=self._controllers)

    @property
    def types(self) -> tuple[Type, ...]:
        return (BLOCK, ROBOT, DIAL)

    @property
    def predicates(self) -> tuple[Predicate, ...]:
        return PREDICATES

    @property
    def controllers(self) -> tuple[Controller, ...]:
        return self._controllers

    def sample_task(self, split: str, rng: np.random.Generator) -> Task:
        if split not in ("demo", "explore", "test"):
            raise ValueError(f"unknown task split {split!r}")
        while True:
            task = world.sample_task(rng, self.moving_dial, self.fingers)
            plan, ok = self.demonstration(task)
            if ok and len(plan) <= MAX_PLAN:
                return task

    def demonstration(self, task: Task) -> tuple[list[Action], bool]:
        """Script: build the tower at the table, then drive to the dial and set it."""
        (robot,) = task.init.objects_of(ROBOT)
        plan, state, ok = build_towers(SYMBOLS, self.simulate, task.init, task.goal, robot)
        if not ok:
            return plan, False
        interp = expert.interpretation(self.fingers)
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
        return expert.interpretation(self.fingers)

    def reference_operators(self) -> list[Operator]:
        return reference.operators(self._controllers)


__all__ = ["TwoRooms"]
