"""The expert's interpretations of Two Rooms' predicates.

The block predicates are the shared tabletop ones; the rest are defined in the module
docstring of :mod:`.world`: NextToTable (near the table station), NextToDial (the dial in
the arm's reach ahead), LightOn / LightOff (the level against LIGHT_THRESHOLD).
"""

from __future__ import annotations

from collections.abc import Sequence

from apl.abstraction import Interpretation, pointwise
from apl.domains.pybullet_world.tabletop import UNIT_FINGERS, FingerFeature
from apl.structs import Object, State

from .world import (
    LIGHT_OFF,
    LIGHT_ON,
    LIGHT_THRESHOLD,
    NEXT_TO_DIAL,
    NEXT_TO_TABLE,
    STATION,
    SYMBOLS,
    base_frame,
    wrap,
)

#: how far from the table station the base still counts as next to the table
TABLE_REACH = 0.1
TABLE_HEADING = 0.2
#: where, in the base's frame, the dial is next to the robot: (ahead range, side limit)
DIAL_AHEAD = (0.3, 0.65)
DIAL_SIDE = 0.3


def next_to_table(state: State, objects: Sequence[Object]) -> bool:
    x, y, rot, _ = state[objects[0]]
    near = abs(x - STATION[0]) <= TABLE_REACH and abs(y - STATION[1]) <= TABLE_REACH
    return bool(near and abs(wrap(rot - STATION[2])) <= TABLE_HEADING)


def next_to_dial(state: State, objects: Sequence[Object]) -> bool:
    robot, dial = objects
    ahead, side = base_frame(state[robot], state[dial])
    return bool(DIAL_AHEAD[0] <= ahead <= DIAL_AHEAD[1] and abs(side) <= DIAL_SIDE)


def light_on(state: State, objects: Sequence[Object]) -> bool:
    return bool(state[objects[0]][2] >= LIGHT_THRESHOLD)


def interpretation(fingers: FingerFeature = UNIT_FINGERS) -> Interpretation:
    """The expert's interpretation for states whose ``fingers`` feature is ``fingers``."""
    return {
        **SYMBOLS.interpretation(fingers),
        NEXT_TO_TABLE: pointwise(next_to_table),
        NEXT_TO_DIAL: pointwise(next_to_dial),
        LIGHT_ON: pointwise(light_on),
        LIGHT_OFF: pointwise(lambda s, o: not light_on(s, o)),
    }
