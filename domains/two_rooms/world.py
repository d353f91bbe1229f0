"""Two Rooms' objects, PyBullet world and task sampler.

The layout (metres, floor at z = 0, walls 0.3 high), chosen where the paper is silent:

* the table room, x in [0, 2], y in [0, 2], with a table whose top is at z = 0.4 and whose
  work area is x in [1.15, 1.45], y in [0.75, 1.25];
* a hallway, x in [0.5, 1.1], y in [2, 3.5], through the table room's north wall;
* the dial room, x in [0, 2], y in [3.5, 5.5]; the dial stands at its centre, DIAL_FIXED =
  (1.0, 4.5), its knob 0.49 high. This is where the authors' playroom has it: their dial is
  at (125, 15), the centre of a 30 x 30 room spanning x in [110, 140], y in [0, 30], and it
  never moves. With ``moving_dial`` (the domain's ``dial = "moving"``) each task draws the
  dial's position uniformly from DIAL_REGION, x in [0.6, 1.4], y in [4.2, 4.8], instead.

The robot is a Panda on a mobile base (a cart 0.3 m square whose top is level with the
table). Its features are the base's ``x, y``, its heading ``rot`` (radians, 0 facing +x)
and ``fingers`` (encoded as in Blocks: 1 open, 0 closed by default; see
:class:`~apl.domains.pybullet_world.tabletop.FingerFeature`). Every controller ends with
the arm at HOME, a point 0.5 m ahead of the base and 0.35 m above the table height, so the
arm's pose is a function of the base; a held block rides there. Tasks start with the base
at the table (0.8, 1.0, heading 0, plus up to 2 cm and 0.05 rad of noise), which puts the
work area where it is in Blocks.

* ``MoveTableToDial(robot, dial; dx, dy, drot)`` moves the base to the dial's position plus
  (dx, dy), heading towards the dial turned by drot. The move is a kinematic jump: only
  the end pose is checked, and it fails when the cart would end up outside the dial room
  or in a wall or the dial's pedestal. A held block rides along (at HOME it clears the
  walls and the dial).
* ``TurnOnDial`` / ``TurnOffDial(robot, dial; dx, dy, dz)`` put the empty hand at the top of
  the knob plus (dx, dy, dz); within TURN_RADIUS of the knob they set the level to 1 / 0.
* ``Pick``, ``Stack``, ``PutOnTable`` are those of Blocks; out of the arm's reach they fail.

These are the paper's six controllers (CONTROLLERS), with no way back from the dial room.
The authors' playroom also has ``MoveDialToTable``; with ``CONTROLLER_SETS["authors"]``
(the domain's ``controllers = "authors"``) the world takes a seventh, MOVE_BACK:

* ``MoveDialToTable(robot, dial; dx, dy, drot)`` moves the base to the table station plus
  (dx, dy), each within BACK_REACH, heading the station's way turned by drot, within
  BACK_TURN. A kinematic jump like MoveTableToDial: only the end pose is checked, and it
  fails when the cart would end up in a wall or the table. A held block rides along. The
  ranges are apl's: of uniformly drawn moves from next to the dial, 56% succeed (the rest
  run into the table) and 9% end next to the table.

The expert: ``LightOn(d)`` iff the level is at least LIGHT_THRESHOLD (0.5), ``LightOff(d)``
otherwise; ``NextToTable(r)`` iff the base is within 0.1 m and 0.2 rad of the table
station; ``NextToDial(r, d)`` iff the dial lies, in the base's frame, 0.3–0.65 m ahead and
at most 0.3 m to either side (where the arm reaches the knob).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from apl.abstraction import goal_holds
from apl.domains.pybullet_world import Panda, Scene, TabletopArm
from apl.domains.pybullet_world.scene import NAME_ABOVE_HAND, Camera, Label
from apl.domains.pybullet_world.tabletop import (
    BLOCK,
    BLOCK_HALF,
    FINGERS_OPEN,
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
from apl.structs import Action, Array, Controller, Object, Predicate, State, Task, Type

ROBOT = Type("robot", ("x", "y", "rot", "fingers"))
DIAL = Type("dial", ("x", "y", "level"))
TABLE = Table(x_range=(1.15, 1.45), y_range=(0.75, 1.25), top=0.4)
SYMBOLS = TabletopSymbols(ROBOT, TABLE)

STATION = np.array([0.8, 1.0, 0.0])
HOME = np.array([0.5, 0.0, 0.35])
KNOB_Z = 0.49
#: the dial's pedestal, up to the 4 cm knob on top of it
POST_HEIGHT = KNOB_Z - 0.04
TURN_RADIUS = 0.05
LIGHT_THRESHOLD = 0.5
#: the dial's position by default: the dial room's centre, as the authors' (125, 15) is theirs
DIAL_FIXED = (1.0, 4.5)
#: where a moving dial (the ``dial = "moving"`` option) is drawn, around DIAL_FIXED
DIAL_REGION = ((0.6, 1.4), (4.2, 4.8))
#: where the cart's centre may stand in the dial room (walls, less the cart's half width)
DIAL_ROOM = ((0.2, 1.8), (3.7, 5.3))
CART_HALF = 0.15
LAMP_ON, LAMP_OFF = (1.0, 0.85, 0.1, 1.0), (0.2, 0.2, 0.25, 1.0)
WALL_HEIGHT = 0.3
#: the close view looks at the point this far ahead of the base (metres), which at the
#: table station is the work area's near edge
_FOLLOW_AHEAD = 0.4

NEXT_TO_TABLE = Predicate("NextToTable", (ROBOT,))
NEXT_TO_DIAL = Predicate("NextToDial", (ROBOT, DIAL))
LIGHT_ON = Predicate("LightOn", (DIAL,))
LIGHT_OFF = Predicate("LightOff", (DIAL,))
PREDICATES = (*SYMBOLS.predicates, NEXT_TO_TABLE, NEXT_TO_DIAL, LIGHT_ON, LIGHT_OFF)

_POSE = (-1.0, -1.0, -np.pi), (1.0, 1.0, np.pi)
_TOUCH = (-0.1, -0.1, -0.1), (0.1, 0.1, 0.1)
#: how far MoveDialToTable's end pose may lie from the table station, in metres and radians
BACK_REACH, BACK_TURN = 0.2, 0.4
_BACK = (-BACK_REACH, -BACK_REACH, -BACK_TURN), (BACK_REACH, BACK_REACH, BACK_TURN)
MOVE = Controller("MoveTableToDial", (ROBOT, DIAL), *_POSE)
TURN_ON = Controller("TurnOnDial", (ROBOT, DIAL), *_TOUCH)
TURN_OFF = Controller("TurnOffDial", (ROBOT, DIAL), *_TOUCH)
MOVE_BACK = Controller("MoveDialToTable", (ROBOT, DIAL), *_BACK)
#: the paper's six controllers
CONTROLLERS = (*SYMBOLS.controllers, MOVE, TURN_ON, TURN_OFF)
#: the values of the ``controllers`` option, default first: the paper's six, or the
#: authors' seven (with MoveDialToTable)
CONTROLLER_SETS = {"paper": CONTROLLERS, "authors": (*CONTROLLERS, MOVE_BACK)}

ROBOT_OBJ = Object("robot", ROBOT)
DIAL_OBJ = Object("dial", DIAL)
N_BLOCKS = 3

_WALLS = (  # (x0, x1, y0, y1): the rooms' and hallway's walls, with doorways left open
    (0.0, 2.0, 0.0, 0.0), (0.0, 0.0, 0.0, 2.0), (2.0, 2.0, 0.0, 2.0),
    (0.0, 0.5, 2.0, 2.0), (1.1, 2.0, 2.0, 2.0),
    (0.5, 0.5, 2.0, 3.5), (1.1, 1.1, 2.0, 3.5),
    (0.0, 0.5, 3.5, 3.5), (1.1, 2.0, 3.5, 3.5),
    (0.0, 0.0, 3.5, 5.5), (2.0, 2.0, 3.5, 5.5), (0.0, 2.0, 5.5, 5.5),
)  # fmt: skip


def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def base_frame(robot: Array, point: Array) -> Array:
    """``point`` (x, y) in the frame of the base whose features are ``robot``."""
    d = np.asarray(point[:2], dtype=float) - robot[:2]
    c, s = np.cos(robot[2]), np.sin(robot[2])
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def home(robot: Array) -> Array:
    """The world position of the arm's HOME point for base features ``robot``."""
    c, s = np.cos(robot[2]), np.sin(robot[2])
    x, y = robot[0] + c * HOME[0] - s * HOME[1], robot[1] + s * HOME[0] + c * HOME[1]
    return np.array([x, y, TABLE.top + HOME[2]])


def controller_set(name: str) -> tuple[Controller, ...]:
    """The controllers of the set called ``name``; a ValueError names the choices."""
    if name not in CONTROLLER_SETS:
        choices = ", ".join(CONTROLLER_SETS)
        raise ValueError(f"unknown controllers option {name!r}; choose one of {choices}")
    return CONTROLLER_SETS[name]


class TwoRoomsWorld:
    """The PyBullet scene of one Two Rooms instance; states it reads back carry the gripper
    as ``fingers`` encodes it, and it runs the actions of ``controllers`` only."""

    def __init__(
        self,
        gui: bool = False,
        fingers: FingerFeature = UNIT_FINGERS,
        controllers: tuple[Controller, ...] = CONTROLLERS,
    ) -> None:
        self.finger_feature = fingers
        self.controllers = controllers
        self.scene = scene = Scene(BLOCK_HALF, gui=gui)
        scene.add_box([1.3, 3.05, 0.01], [1.0, 2.75, -0.01], [0.85, 0.85, 0.8, 1])
        self.walls = [
            scene.add_box(
                [max((x1 - x0) / 2, 0.025), max((y1 - y0) / 2, 0.025), WALL_HEIGHT / 2],
                [(x0 + x1) / 2, (y0 + y1) / 2, WALL_HEIGHT / 2],
                [0.55, 0.55, 0.6, 1],
            )
            for x0, x1, y0, y1 in _WALLS
        ]
        self.table = scene.add_box([0.35, 0.5, 0.2], [1.35, 1.0, 0.2], [0.62, 0.46, 0.32, 1])
        self.cart = scene.add_box([CART_HALF, CART_HALF, 0.2], [0, 0, 0.2], [0.3, 0.3, 0.33, 1])
        self.pedestal = scene.add_cylinder(
            0.05, POST_HEIGHT, [0, 0, POST_HEIGHT / 2], [0.5, 0.5, 0.5, 1]
        )
        self.knob = scene.add_cylinder(0.02, 0.04, [0, 0, KNOB_Z - 0.02], [0.2, 0.2, 0.2, 1])
        # a disc on the floor that marks the dial from above (scenery only)
        self.marker = scene.add_cylinder(0.12, 0.004, [0, 0, 0.002], [0.9, 0.45, 0.1, 1], False)
        # the light the dial switches: a lamp on the dial room's north wall (scenery only)
        self.lamp = scene.add_box([0.3, 0.06, 0.12], [1.0, 5.4, 0.45], LAMP_OFF, collide=False)
        self.panda = Panda(scene, (0.0, 0.0, TABLE.top))
        self._base: Array = STATION.copy()
        self._level = 0.0
        self.arm = TabletopArm(scene, self.panda, TABLE, lambda _: home(self._base))

    def load(self, state: State) -> tuple[list[Object], Object, Object]:
        """Load ``state``; return its blocks in scene order, its robot and its dial."""
        robots, dials = state.objects_of(ROBOT), state.objects_of(DIAL)
        if len(robots) != 1 or len(dials) != 1:
            raise ValueError(
                f"a Two Rooms state needs one robot and one dial, got {len(robots)} and "
                f"{len(dials)}"
            )
        self._set_base(state[robots[0]])
        dial = state[dials[0]]
        self.scene.move_body(self.pedestal, [dial[0], dial[1], POST_HEIGHT / 2])
        self.scene.move_body(self.knob, [dial[0], dial[1], KNOB_Z - 0.02])
        self.scene.move_body(self.marker, [dial[0], dial[1], 0.002])
        self._level = float(dial[2])
        blocks = self.arm.load_state(state, home(self._base))
        return blocks, robots[0], dials[0]

    def _set_base(self, robot: Array) -> None:
        self._base = np.asarray(robot[:3], dtype=float).copy()
        x, y, rot = self._base
        self.panda.set_base([x, y, TABLE.top], rot)
        self.scene.move_body(self.cart, [x, y, TABLE.top / 2], rot)
        self.arm.yaw = rot

    def read(self, state: State, blocks: list[Object], robot: Object, dial: Object) -> State:
        new = state.copy()
        self.arm.write_blocks(new, blocks)
        new[robot][:] = [*self._base, self.finger_feature.value(self.arm.held is None)]
        new[dial][2] = self._level
        return new

    def simulate(self, state: State, action: Action) -> State:
        check_action("Two Rooms", self.controllers, state, action)
        blocks, robot, dial = self.load(state)
        ctrl = action.controller
        if ctrl in SYMBOLS.controllers:
            ok = self.arm.execute(SYMBOLS, action, blocks)
        elif ctrl == MOVE:
            ok = self._move(state[dial], action.params)
        elif ctrl == MOVE_BACK:
            ok = self._move_back(action.params)
        else:
            ok = self._turn(state[dial], action.params, on=ctrl == TURN_ON)
        return self.read(state, blocks, robot, dial) if ok else state.copy()

    def _move(self, dial: Array, params: tuple[float, ...]) -> bool:
        dx, dy, drot = params
        x, y = dial[0] + dx, dial[1] + dy
        (x0, x1), (y0, y1) = DIAL_ROOM
        if not (x0 <= x <= x1 and y0 <= y <= y1):
            return False
        rot = wrap(np.arctan2(-dy, -dx) + drot)
        return self._jump(np.array([x, y, rot]), [*self.walls, self.pedestal])

    def _move_back(self, params: tuple[float, ...]) -> bool:
        return self._jump(STATION + np.asarray(params, dtype=float), [*self.walls, self.table])

    def _jump(self, base: Array, obstacles: list[int]) -> bool:
        """Put the base at ``base`` (x, y, rot) with the hand, and a held block, at HOME;
        False when the cart then overlaps any of ``obstacles``."""
        self._set_base(base)
        self.arm.move_hand(home(self._base))
        return not self.scene.penetrates(self.cart, obstacles)

    def _turn(self, dial: Array, params: tuple[float, ...], on: bool) -> bool:
        if self.arm.held is not None:
            return False
        offset = np.asarray(params, dtype=float)
        self.panda.set_fingers(FINGERS_OPEN)
        knob = np.array([dial[0], dial[1], KNOB_Z])
        if not self.panda.reach(knob + offset, self.arm.yaw):
            return False
        if np.linalg.norm(offset) > TURN_RADIUS:
            return False
        self._level = 1.0 if on else 0.0
        return True

    def roundtrip(self, state: State) -> State:
        """Load ``state`` and read it straight back: equal to ``state`` if the world holds it."""
        loaded = self.load(state)
        if not self.arm.pose():
            raise ValueError("the arm cannot reach its home pose from this base pose")
        return self.read(state, *loaded)

    def render(self, state: State, size: tuple[int, int] = (960, 360)) -> np.ndarray:
        """The two rooms from above (left), the robot and dial named, beside a close view
        that follows the robot (right), from behind it on its left (at the table station,
        a view of the table), naming every object it shows."""
        blocks, robot, dial = self.load(state)
        self.arm.pose()
        lit = self._level >= LIGHT_THRESHOLD
        self.scene.recolor(self.lamp, LAMP_ON if lit else LAMP_OFF)
        width, height = size
        half = (width // 2, height)
        hand = home(self._base)
        x, y, rot = self._base
        knob = state[dial][:2]
        named = [
            Label(robot.name, hand + NAME_ABOVE_HAND),
            Label(dial.name, [knob[0], knob[1], KNOB_Z + 0.03]),
        ]
        overview = [replace(label, always=True) for label in named]
        rooms = self.scene.image(Camera([1.0, 2.75, 0.0], 5.2, -90.0, -89.0, half), overview)
        ahead = np.array([np.cos(rot), np.sin(rot)]) * _FOLLOW_AHEAD
        follow = Camera(
            [x + ahead[0], y + ahead[1], TABLE.top + 0.1], 1.3, 60.0 + np.degrees(rot), -35.0, half
        )
        close = self.scene.image(follow, [*self.scene.block_labels(blocks), *named])
        return np.concatenate([rooms, close], axis=1)

    def close(self) -> None:
        self.scene.close()


def sample_state(
    rng: np.random.Generator, moving_dial: bool = False, fingers: FingerFeature = UNIT_FINGERS
) -> State:
    """Blocks in random piles on the table, the robot at the table with its hand open, the
    dial at DIAL_FIXED (with ``moving_dial``, anywhere in DIAL_REGION) with a uniform level.

    The moving dial's position is drawn either way, so that a seed gives the same piles,
    robot poses and levels with the dial fixed or moving: the two differ only where the
    dial stands."""
    blocks = [Object(f"b{i}", BLOCK) for i in range(N_BLOCKS)]
    while True:
        positions = pile_positions(sample_piles(blocks, rng, 0.5), TABLE, rng)
        if positions is not None:
            break
    data: dict[Object, Array] = dict(
        zip(blocks, block_features([positions[b] for b in blocks], None), strict=True)
    )
    noise = rng.uniform(-1.0, 1.0, size=3) * np.array([0.02, 0.02, 0.05])
    data[ROBOT_OBJ] = np.array([*(STATION + noise), fingers.open])
    (x0, x1), (y0, y1) = DIAL_REGION
    drawn = (rng.uniform(x0, x1), rng.uniform(y0, y1))
    x, y = drawn if moving_dial else DIAL_FIXED
    data[DIAL_OBJ] = np.array([x, y, rng.uniform(0.0, 1.0)])
    return State(data)


def sample_task(
    rng: np.random.Generator, moving_dial: bool = False, fingers: FingerFeature = UNIT_FINGERS
) -> Task:
    """Random piles and dial level (see :func:`sample_state`); the goal is a tower that does
    not hold yet and the light in the state opposite to its initial one."""
    state = sample_state(rng, moving_dial, fingers)
    light = LIGHT_OFF if state[DIAL_OBJ][2] >= LIGHT_THRESHOLD else LIGHT_ON
    blocks = state.objects_of(BLOCK)
    interpretation = SYMBOLS.interpretation(fingers)
    while True:
        tower = tower_goal(sample_piles(blocks, rng, 0.3))
        if tower and not goal_holds(state, tower, interpretation):
            return Task(state, tower | {light(DIAL_OBJ)})
