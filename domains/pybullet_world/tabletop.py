"""Blocks on a table: the types, predicates, controllers and expert shared by Blocks and Two Rooms.

A block's features are its centre ``x, y, z`` (world frame, metres), ``held`` (1 while in
the hand) and ``clear`` (1 when it is not held and no block rests on it). The ``clear`` bit
is there because a predicate classifier sees only its arguments' features (paper, appendix).

The expert's interpretations, all read from the arguments' features:

* ``On(a, b)``: neither is held, a's centre lies over b's top face (|dx|, |dy| <= half a
  block) and a's centre is one block height above b's, within ON_TOLERANCE.
* ``OnTable(b)``: not held and b's centre is half a block above the table top, within
  ON_TOLERANCE.
* ``Clear(b)``: the clear bit. ``Holding(r, b)``: the held bit. ``GripperOpen(r)``: the
  robot's ``fingers`` feature is nearer its open value than its closed one.

The ``fingers`` feature, what a classifier sees of the gripper, is chosen where the paper is
silent ("a (symmetric) value for the finger joints"), as a :class:`FingerFeature`:

* ``unit`` (the default, as in the authors' code): 1 open, 0 closed, so open and closed
  differ by as much as a pose column varies;
* ``metres``: the finger joint itself, FINGERS_OPEN (0.04) or FINGERS_CLOSED (0.0237), a
  range of 0.016 that the classifiers' scaling leaves as it is (docs/deviations.md).

The physics is the same under both: the Panda's fingers move to FINGERS_OPEN or
FINGERS_CLOSED, and only the number written into the state differs.

Goals are towers: ``On`` for each consecutive pair of a pile and ``OnTable`` for its bottom.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from apl.abstraction import AtomClassifier, pointwise
from apl.structs import Action, Array, Controller, GroundAtom, Object, Predicate, State, Type

BLOCK_SIZE = 0.045
BLOCK_HALF = BLOCK_SIZE / 2
ON_TOLERANCE = 0.01
FINGERS_OPEN = 0.04
#: each finger's joint value when closed on a block (the pads touch its faces)
FINGERS_CLOSED = BLOCK_HALF + 0.0012
#: a released block starts this far above whatever it is put on, then falls and settles
DROP = 0.002
#: the open hand over a block spans ±0.036 m in x and ±0.107 m in y (measured from the
#: Panda's link boxes); another block closer than this in both axes is in its way
CLEAR_X = 0.065
CLEAR_Y = 0.14


@dataclass(frozen=True)
class FingerFeature:
    """The values the robot's ``fingers`` feature takes with the hand open and closed."""

    open: float
    closed: float

    def value(self, is_open: bool) -> float:
        """The feature's value for an open (True) or closed hand."""
        return self.open if is_open else self.closed

    def is_open(self, value: float) -> bool:
        """Whether a feature value is nearer the open value than the closed one."""
        return bool(abs(value - self.open) < abs(value - self.closed))


#: the encodings of the ``fingers`` feature a domain can be built with, default first
FINGER_FEATURES = {
    "unit": FingerFeature(open=1.0, closed=0.0),
    "metres": FingerFeature(open=FINGERS_OPEN, closed=FINGERS_CLOSED),
}
UNIT_FINGERS = FINGER_FEATURES["unit"]


def finger_feature(name: str) -> FingerFeature:
    """The :class:`FingerFeature` called ``name``; a ValueError names the choices."""
    if name not in FINGER_FEATURES:
        raise ValueError(
            f"unknown fingers option {name!r}; choose one of {', '.join(FINGER_FEATURES)}"
        )
    return FINGER_FEATURES[name]


BLOCK = Type("block", ("x", "y", "z", "held", "clear"))
ON = Predicate("On", (BLOCK, BLOCK))
ON_TABLE = Predicate("OnTable", (BLOCK,))
CLEAR = Predicate("Clear", (BLOCK,))


@dataclass(frozen=True)
class Table:
    """The rectangle of a table top where blocks are put, in world coordinates."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    top: float

    def to_world(self, u: float, v: float) -> Array:
        """Normalised place coordinates in [0, 1]^2 to a world (x, y)."""
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.array([x0 + u * (x1 - x0), y0 + v * (y1 - y0)])

    def to_unit(self, x: float, y: float) -> Array:
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.array([(x - x0) / (x1 - x0), (y - y0) / (y1 - y0)])

    def rest_z(self, level: int) -> float:
        """The centre height of the block ``level`` blocks up a pile (0 on the table)."""
        return self.top + BLOCK_HALF + level * BLOCK_SIZE


class TabletopSymbols:
    """The predicates and controllers over blocks for one robot type on one table.

    Blocks and Two Rooms have different robot types, so ``Holding``, ``GripperOpen`` and
    the three controllers are made per robot type; the block predicates are shared.
    """

    def __init__(self, robot: Type, table: Table) -> None:
        self.robot = robot
        self.table = table
        self.on, self.on_table, self.clear = ON, ON_TABLE, CLEAR
        self.gripper_open = Predicate("GripperOpen", (robot,))
        self.holding = Predicate("Holding", (robot, BLOCK))
        self.pick = Controller("Pick", (robot, BLOCK), (), ())
        self.stack = Controller("Stack", (robot, BLOCK), (), ())
        self.put_on_table = Controller("PutOnTable", (robot,), (0.0, 0.0), (1.0, 1.0))
        self._fingers = robot.feature_index("fingers")

    @property
    def predicates(self) -> tuple[Predicate, ...]:
        return (self.on, self.on_table, self.gripper_open, self.holding, self.clear)

    @property
    def controllers(self) -> tuple[Controller, ...]:
        return (self.pick, self.stack, self.put_on_table)

    def interpretation(
        self, fingers: FingerFeature = UNIT_FINGERS
    ) -> dict[Predicate, AtomClassifier]:
        """The expert's interpretation, for states whose ``fingers`` feature is ``fingers``."""
        top = self.table.top
        column = self._fingers

        def on_table(state: State, objs: Sequence[Object]) -> bool:
            x = state[objs[0]]
            return bool(x[3] < 0.5 and abs(x[2] - top - BLOCK_HALF) <= ON_TOLERANCE)

        return {
            self.on: pointwise(lambda s, o: rests_on(s[o[0]], s[o[1]])),
            self.on_table: pointwise(on_table),
            self.gripper_open: pointwise(lambda s, o: fingers.is_open(s[o[0]][column])),
            self.holding: pointwise(lambda s, o: bool(s[o[1]][3] > 0.5)),
            self.clear: pointwise(lambda s, o: bool(s[o[0]][4] > 0.5)),
        }


def rests_on(upper: Array, lower: Array) -> bool:
    """The geometry of ``On``, from two block feature vectors."""
    if upper[3] > 0.5 or lower[3] > 0.5:
        return False
    d = upper[:3] - lower[:3]
    return bool(
        abs(d[0]) <= BLOCK_HALF
        and abs(d[1]) <= BLOCK_HALF
        and abs(d[2] - BLOCK_SIZE) <= ON_TOLERANCE
    )


def clear_bits(features: Sequence[Array]) -> list[float]:
    """Each block's clear bit: not held, and no block rests on it."""
    bits = []
    for i, lower in enumerate(features):
        covered = any(rests_on(upper, lower) for j, upper in enumerate(features) if j != i)
        bits.append(0.0 if lower[3] > 0.5 or covered else 1.0)
    return bits


def in_the_way(xy: Array, others: Sequence[Array]) -> bool:
    """Whether a block at ``xy`` would be too close to any of ``others`` for the hand."""
    return any(abs(xy[0] - o[0]) < CLEAR_X and abs(xy[1] - o[1]) < CLEAR_Y for o in others)


def free_spot(
    table: Table, others: Sequence[Array], rng: np.random.Generator | None
) -> Array | None:
    """Normalised coordinates of a table spot the hand can put a block on and pick it from.

    With a generator, a uniformly random free spot (by rejection); without one, the first
    free point of a fixed grid, so a scripted demonstrator stays deterministic.
    """
    if rng is not None:
        for _ in range(100):
            uv = rng.uniform(0.0, 1.0, size=2)
            if not in_the_way(table.to_world(*uv), others):
                return uv
    for u in np.linspace(0.0, 1.0, 7):
        for v in np.linspace(0.0, 1.0, 7):
            uv = np.array([u, v])
            if not in_the_way(table.to_world(*uv), others):
                return uv
    return None


def sample_piles(
    blocks: Sequence[Object], rng: np.random.Generator, p_new: float
) -> list[list[Object]]:
    """A random partition of ``blocks`` into piles, each listed bottom first.

    Each block after the first starts a new pile with probability ``p_new``.
    """
    order = [blocks[i] for i in rng.permutation(len(blocks))]
    piles: list[list[Object]] = [[order[0]]]
    for block in order[1:]:
        if rng.uniform() < p_new:
            piles.append([block])
        else:
            piles[-1].append(block)
    return piles


def pile_positions(
    piles: Sequence[Sequence[Object]], table: Table, rng: np.random.Generator
) -> dict[Object, Array] | None:
    """Block centres for ``piles`` at random table spots the hand can work between."""
    bases: list[Array] = []
    for _ in piles:
        for _attempt in range(200):
            xy = table.to_world(*rng.uniform(0.0, 1.0, size=2))
            if not in_the_way(xy, bases):
                bases.append(xy)
                break
        else:
            return None
    return {
        block: np.array([xy[0], xy[1], table.rest_z(level)])
        for pile, xy in zip(piles, bases, strict=True)
        for level, block in enumerate(pile)
    }


def block_features(positions: Sequence[Array], held: int | None) -> list[Array]:
    """Feature vectors of blocks at ``positions`` when block ``held`` (an index) is in the
    hand, with the clear bits worked out from the geometry."""
    feats = [
        np.array([*np.asarray(pos, dtype=float)[:3], float(i == held), 0.0])
        for i, pos in enumerate(positions)
    ]
    for feat, bit in zip(feats, clear_bits(feats), strict=True):
        feat[4] = bit
    return feats


def tower_goal(piles: Sequence[Sequence[Object]]) -> frozenset[GroundAtom]:
    """``On`` for each consecutive pair and ``OnTable`` for the bottom of every pile of two or
    more; single blocks are left free."""
    atoms: set[GroundAtom] = set()
    for pile in piles:
        if len(pile) < 2:
            continue
        atoms.add(ON_TABLE(pile[0]))
        atoms.update(ON(upper, lower) for lower, upper in itertools.pairwise(pile))
    return frozenset(atoms)


def check_action(
    domain: str, controllers: Sequence[Controller], state: State, action: Action
) -> None:
    """Raise a ValueError naming what is wrong with ``action`` in ``state``, if anything."""
    if action.controller not in controllers:
        raise ValueError(f"{domain} has no controller {action.controller.name!r}")
    action.controller.check(action.objects, action.params)
    for obj in action.objects:
        if obj not in state:
            raise ValueError(f"action {action} names {obj.name}, which the state lacks")
