"""Blocks and Two Rooms with the other side of each option docs/deviations.md lists.

Each is a drop-in domain plugin (``apl learn --plugins examples/departures --domain NAME``)
that builds the registered domain with one choice changed. The choices apl used before it
followed the authors' code:

* ``blocks_metres``: Blocks with the finger joint in metres (0.04 open, 0.0237 closed) as
  the robot's ``fingers`` feature;
* ``two_rooms_moving``: Two Rooms with the dial's position drawn per task;
* ``two_rooms_metres``: Two Rooms with the finger joint in metres;
* ``two_rooms_legacy``: Two Rooms with both, the domain as apl had it before.

The authors' choices where apl's defaults keep their own:

* ``blocks_fixed_pose``: Blocks whose robot pose stays at the hand's home point;
* ``two_rooms_authors``: Two Rooms with the authors' seventh controller, MoveDialToTable.

Tasks are seeded by split and run seed only, so a seed gives the same tasks here as under
the registered name but for the option's own change.
"""

from __future__ import annotations

from apl.domains.blocks import Blocks
from apl.domains.two_rooms import TwoRooms
from apl.registry import plugin


@plugin("domains", "blocks_metres")
def blocks_metres(gui: bool = False) -> Blocks:
    """Blocks whose ``fingers`` feature is the joint value in metres."""
    return Blocks(gui=gui, fingers="metres")


@plugin("domains", "blocks_fixed_pose")
def blocks_fixed_pose(gui: bool = False) -> Blocks:
    """Blocks whose robot ``x, y, z`` stay at the hand's home point in every state."""
    return Blocks(gui=gui, robot_pose="fixed")


@plugin("domains", "two_rooms_moving")
def two_rooms_moving(gui: bool = False) -> TwoRooms:
    """Two Rooms whose dial stands somewhere else in every task."""
    return TwoRooms(gui=gui, dial="moving")


@plugin("domains", "two_rooms_metres")
def two_rooms_metres(gui: bool = False) -> TwoRooms:
    """Two Rooms whose ``fingers`` feature is the joint value in metres."""
    return TwoRooms(gui=gui, fingers="metres")


@plugin("domains", "two_rooms_legacy")
def two_rooms_legacy(gui: bool = False) -> TwoRooms:
    """Two Rooms with a moving dial and the fingers in metres."""
    return TwoRooms(gui=gui, dial="moving", fingers="metres")


@plugin("domains", "two_rooms_authors")
def two_rooms_authors(gui: bool = False) -> TwoRooms:
    """Two Rooms with MoveDialToTable, the way back from the dial room, and its operator."""
    return TwoRooms(gui=gui, controllers="authors")
