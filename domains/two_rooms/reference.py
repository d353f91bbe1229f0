"""Hand-written operators and samplers for Two Rooms.

The four block operators of Blocks, each also needing ``NextToTable``; MoveTableToDial,
whose sampler puts the base 0.4–0.5 m from the dial, facing it, inside the dial room; and
the two dial operators, whose samplers aim the hand at the knob with millimetre noise.
With the authors' MoveDialToTable controller, its operator too: from next to the dial back
to next to the table, its sampler the station with the task start's noise.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from apl.domains.pybullet_world.towers import tabletop_operators
from apl.operators import Operator
from apl.structs import Array, Controller, Object, State, Variable

from .world import (
    CONTROLLERS,
    DIAL,
    DIAL_ROOM,
    LIGHT_OFF,
    LIGHT_ON,
    MOVE,
    MOVE_BACK,
    NEXT_TO_DIAL,
    NEXT_TO_TABLE,
    ROBOT,
    SYMBOLS,
    TURN_OFF,
    TURN_ON,
)

_ROBOT = Variable("?robot", ROBOT)
_DIAL = Variable("?dial", DIAL)


def move_sampler(state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
    """A base pose 0.4–0.5 m from the dial at a random bearing, facing it, in the room."""
    dial = state[objects[1]]
    (x0, x1), (y0, y1) = DIAL_ROOM
    for _ in range(100):
        bearing = rng.uniform(-np.pi, np.pi)
        offset = rng.uniform(0.4, 0.5) * np.array([np.cos(bearing), np.sin(bearing)])
        x, y = dial[:2] + offset
        if x0 + 0.05 <= x <= x1 - 0.05 and y0 + 0.05 <= y <= y1 - 0.05:
            return np.array([*offset, rng.normal(0.0, 0.05)])
    return np.array([0.0, -0.45, 0.0])


def back_sampler(state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
    """The table station, with the task start's noise (2 cm, 0.05 rad)."""
    return rng.uniform(-1.0, 1.0, size=3) * np.array([0.02, 0.02, 0.05])


def touch_sampler(state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
    """Aim at the top of the knob, with a few millimetres of noise."""
    return rng.normal(0.0, 0.005, size=3)


def operators(controllers: tuple[Controller, ...] = CONTROLLERS) -> list[Operator]:
    """The reference operators of the domain with ``controllers`` (the paper's six by
    default; with MoveDialToTable among them, its operator is the last)."""
    at_table = NEXT_TO_TABLE.lifted(_ROBOT)
    at_dial = NEXT_TO_DIAL.lifted(_ROBOT, _DIAL)
    hand_empty = SYMBOLS.gripper_open.lifted(_ROBOT)
    on, off = LIGHT_ON.lifted(_DIAL), LIGHT_OFF.lifted(_DIAL)
    move = Operator(
        "MoveTableToDial",
        (_ROBOT, _DIAL),
        frozenset({at_table}),
        frozenset({at_dial}),
        frozenset({at_table}),
        MOVE,
        (_ROBOT, _DIAL),
        move_sampler,
    )
    turn_on = Operator(
        "TurnOnDial",
        (_ROBOT, _DIAL),
        frozenset({at_dial, hand_empty, off}),
        frozenset({on}),
        frozenset({off}),
        TURN_ON,
        (_ROBOT, _DIAL),
        touch_sampler,
    )
    turn_off = Operator(
        "TurnOffDial",
        (_ROBOT, _DIAL),
        frozenset({at_dial, hand_empty, on}),
        frozenset({off}),
        frozenset({on}),
        TURN_OFF,
        (_ROBOT, _DIAL),
        touch_sampler,
    )
    back = Operator(
        "MoveDialToTable",
        (_ROBOT, _DIAL),
        frozenset({at_dial}),
        frozenset({at_table}),
        frozenset({at_dial}),
        MOVE_BACK,
        (_ROBOT, _DIAL),
        back_sampler,
    )
    blocks = tabletop_operators(SYMBOLS, _ROBOT, frozenset({at_table}))
    return [*blocks, move, turn_on, turn_off, *([back] if MOVE_BACK in controllers else [])]
