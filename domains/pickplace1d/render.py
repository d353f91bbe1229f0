"""PickPlace1D drawn with PyBullet, so that every domain renders the same way.

The line [0, 1] becomes one metre of a table seen from the side: targets are flat strips
on the table top, blocks are boxes as wide as their ``width``, and the gripper is a palm
with two fingers at the hand's ``x``, high when carrying and open or closed as ``fingers``
says. The held block is drawn between the fingers. Each block's name stands above it (a held
one's beside the gripper), each target's below the table's front edge under it, and the
robot's above the gripper. Each call builds the scene in a fresh PyBullet client and
disconnects, because PickPlace1D's simulator needs no physics and so keeps no client of
its own.
"""

from __future__ import annotations

import numpy as np

from apl.domains.pybullet_world.scene import BLOCK_COLORS, Camera, Label, Scene
from apl.structs import State

from .world import BLOCK, ROBOT_OBJ, TARGET, held_block

_DEPTH = 0.06
_HEIGHT = 0.05
#: gripper height above the table for the hand's y feature 0.5 (down) and 1.0 (carrying)
_HAND_Z = {False: 0.11, True: 0.2}
#: where targets' names stand: under the table top's front edge
_TARGET_LABEL = (-0.1, -0.04)


def _lighter(rgba: tuple[float, ...]) -> tuple[float, ...]:
    return (*(0.5 + c / 2 for c in rgba[:3]), 1.0)


def render_state(state: State, size: tuple[int, int] = (480, 240)) -> np.ndarray:
    """An RGB image (height, width, 3) uint8 of a PickPlace1D state."""
    scene = Scene(block_half=_HEIGHT / 2)
    labels: list[Label] = []
    try:
        scene.add_box([0.55, 0.1, 0.02], [0.5, 0.0, -0.02], (0.62, 0.46, 0.32, 1), collide=False)
        for i, target in enumerate(state.objects_of(TARGET)):
            pose, width = state[target]
            rgba = _lighter(BLOCK_COLORS[i % len(BLOCK_COLORS)])
            scene.add_box([width / 2, 0.08, 0.001], [pose, 0.0, 0.001], rgba, collide=False)
            labels.append(Label(target.name, [pose, *_TARGET_LABEL], "below"))
        held = held_block(state)
        x, y, fingers = state[ROBOT_OBJ]
        hand_z = _HAND_Z[y > 0.75]
        for i, block in enumerate(state.objects_of(BLOCK)):
            pose, width, _ = state[block]
            z = hand_z - 0.03 if block == held else _HEIGHT / 2
            half = [width / 2, _DEPTH / 2, _HEIGHT / 2]
            scene.add_box(half, [pose, 0.0, z], BLOCK_COLORS[i % len(BLOCK_COLORS)], collide=False)
            if block == held:  # beside the fingers, clear of the robot's name
                labels.append(Label(block.name, [pose + width / 2 + 0.01, 0.0, z], "right"))
            else:
                labels.append(Label(block.name, [pose, 0.0, z + _HEIGHT / 2]))
        grey = (0.35, 0.35, 0.4, 1)
        scene.add_box([0.06, 0.02, 0.012], [x, 0.0, hand_z + 0.03], grey, collide=False)
        gap = 0.055 if fingers > 0.5 else 0.0
        if held is not None:
            gap = float(state[held][1]) / 2 + 0.006
        for side in (-1.0, 1.0):
            pos = [x + side * max(gap, 0.01), 0.0, hand_z - 0.01]
            scene.add_box([0.005, 0.015, 0.03], pos, grey, collide=False)
        labels.append(Label(ROBOT_OBJ.name, [x, 0.0, hand_z + 0.045]))
        return scene.image(Camera([0.5, 0.0, 0.06], 0.68, 0.0, -15.0, size), labels)
    finally:
        scene.close()
