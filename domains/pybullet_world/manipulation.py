"""Pick, Stack and PutOnTable executed by a Panda on a scene of blocks.

Each controller moves the arm kinematically through its key poses (over the block, down to
the grasp or release pose, back up to a retreat pose), checking at each that inverse
kinematics reaches it and, at the grasp and release poses, that the hand and the held block
hit no other block. Any failed check fails the whole controller, and the caller returns the
state unchanged. Only a release runs physics: the hand lets go a few millimetres above the
support, retreats, and the scene steps until the blocks are still, so a block put half off
another really falls.

While held, a block moves with the hand: it is posed at the grasp point plus the offset it
was grasped with. No physics step runs while a block is held, so this is what a fixed
grasp constraint would do, without the cost of stepping.

Hand positions are the controllers' commanded grasp points: inverse kinematics reaches each
within REACH_TOLERANCE or the controller fails, and the state records the command, so that
states round-trip exactly through the world.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from apl.structs import Action, Array, Object, State

from .panda import Panda
from .scene import Scene
from .tabletop import (
    BLOCK,
    BLOCK_HALF,
    BLOCK_SIZE,
    DROP,
    FINGERS_CLOSED,
    FINGERS_OPEN,
    Table,
    TabletopSymbols,
    block_features,
)

#: maps where the hand worked (a grasp or release point) to where it retreats afterwards
Retreat = Callable[[Array], Array]


class TabletopArm:
    """A Panda working on the blocks of a scene, with the hand's load tracked between calls."""

    def __init__(self, scene: Scene, panda: Panda, table: Table, retreat: Retreat) -> None:
        self.scene = scene
        self.panda = panda
        self.table = table
        self.retreat = retreat
        self.hand = np.zeros(3)
        #: the hand's heading about the vertical (Two Rooms turns it with the base)
        self.yaw = 0.0
        self.held: int | None = None
        self._offset = np.zeros(3)

    def load(self, positions: Sequence[Array], hand: Array, held: int | None) -> None:
        """Put the blocks in place and the hand's load in it; the arm itself is posed lazily."""
        self.scene.load_blocks(positions)
        self.hand = np.asarray(hand, dtype=float).copy()
        self.held = held
        self._offset = (
            np.zeros(3) if held is None else np.asarray(positions[held], dtype=float) - self.hand
        )

    def load_state(self, state: State, hand: Array) -> list[Object]:
        """Load a state's blocks, with ``hand`` as the grasp point; return the blocks in
        scene order (block i of the list is scene block i)."""
        blocks = state.objects_of(BLOCK)
        held = [i for i, b in enumerate(blocks) if state[b][3] > 0.5]
        if len(held) > 1:
            names = ", ".join(blocks[i].name for i in held)
            raise ValueError(f"the state holds more than one block ({names})")
        self.load([state[b][:3] for b in blocks], hand, held[0] if held else None)
        return blocks

    def write_blocks(self, state: State, blocks: Sequence[Object]) -> None:
        """Write the scene's block features into ``state`` (a copy the caller owns)."""
        positions = [self.scene.block_position(i) for i in range(len(blocks))]
        for block, feat in zip(blocks, block_features(positions, self.held), strict=True):
            state[block][:] = feat

    @property
    def fingers(self) -> float:
        return FINGERS_OPEN if self.held is None else FINGERS_CLOSED

    def execute(self, symbols: TabletopSymbols, action: Action, blocks: list[Object]) -> bool:
        """Run a Pick, Stack or PutOnTable action; False when it fails."""
        ctrl = action.controller
        if ctrl == symbols.pick:
            return self.pick(blocks.index(action.objects[1]))
        if ctrl == symbols.stack:
            return self.stack(blocks.index(action.objects[1]))
        if ctrl == symbols.put_on_table:
            return self.put(*action.params)
        raise ValueError(f"{ctrl.name} is not a tabletop controller")

    def pose(self) -> bool:
        """Pose the arm at the current hand position (for rendering and collision checks)."""
        self.panda.set_fingers(self.fingers)
        return self.panda.reach(self.hand, self.yaw)

    def _others(self, *exclude: int) -> list[int]:
        return [b for i, b in enumerate(self.scene.blocks) if i not in exclude]

    def move_hand(self, hand: Array) -> None:
        """Move the hand, and the block in it, to ``hand`` (when the robot's base moved)."""
        self.hand = np.asarray(hand, dtype=float).copy()
        if self.held is not None:
            self.scene.place_block(self.held, self.hand + self._offset)

    def pick(self, block: int) -> bool:
        """Grasp ``block`` at its centre with an empty hand and lift it to the retreat pose."""
        if self.held is not None:
            return False
        target = self.scene.block_position(block)
        self.panda.set_fingers(FINGERS_OPEN)
        if not self.panda.reach(target, self.yaw) or self.panda.touches(self._others(block)):
            return False
        up = self.retreat(target)
        if not self.panda.reach(up, self.yaw):
            return False
        self.held, self._offset, self.hand = block, np.zeros(3), up
        self.scene.place_block(block, up)
        return True

    def stack(self, block: int) -> bool:
        """Put the held block centred on top of ``block``."""
        if self.held is None or block == self.held:
            return False
        lower = self.scene.block_position(block)
        return self._release(lower + np.array([0.0, 0.0, BLOCK_SIZE + DROP]))

    def put(self, u: float, v: float) -> bool:
        """Put the held block on the table at normalised point (u, v); fail where another
        block's footprint overlaps that spot.

        Lowering it onto whatever was there instead put blocks on other blocks, or half on
        one, where they fell against a tower: a PutOnTable that stacks is the Stack
        operator again under another controller, and a block left leaning is in a state no
        operator describes. Both were learned from exploration (docs/domains.md).
        """
        if self.held is None:
            return False
        x, y = self.table.to_world(u, v)
        for i in range(len(self.scene.blocks)):
            other = self.scene.block_position(i)
            if i != self.held and abs(other[0] - x) < BLOCK_SIZE and abs(other[1] - y) < BLOCK_SIZE:
                return False
        return self._release(np.array([x, y, self.table.top + BLOCK_HALF + DROP]))

    def _release(self, block_target: Array) -> bool:
        assert self.held is not None
        held = self.held
        grasp = block_target - self._offset
        self.panda.set_fingers(FINGERS_CLOSED)
        if not self.panda.reach(grasp, self.yaw):
            return False
        self.scene.place_block(held, block_target)
        others = self._others(held)
        if self.scene.penetrates(self.scene.blocks[held], others) or self.panda.touches(others):
            return False
        up = self.retreat(grasp)
        self.panda.set_fingers(FINGERS_OPEN)
        if not self.panda.reach(up, self.yaw):
            return False
        self.held, self._offset, self.hand = None, np.zeros(3), up
        self.scene.settle()
        return True
