"""One PyBullet client per domain instance: static boxes, a pool of dynamic blocks, a camera.

The scene is built once and then reloaded from each state, so that a transition is a pure
function of (state, action). Three things would otherwise leak history into a transition,
and each is closed here:

* Bullet keeps contact manifolds between calls and warm-starts its solver from them. Moving
  every block far apart and running collision detection drops all block manifolds before the
  new poses are set (measured: without it, the same drop lands up to 1.4 mm differently
  depending on the previous call).
* Bodies that rest for a while are put to sleep; sleeping is disabled for blocks.
* A state holds no block orientations or velocities: blocks load axis-aligned and at rest.

Blocks are created on first need and parked (far away, colliding with nothing) when a state
has fewer, so one scene serves tasks with any number of blocks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data

from apl.pictures import Side, Tag, draw_names
from apl.structs import Array, Object

#: a 3D point or vector, as a list or an array
Vec = Sequence[float] | Array

TIME_STEP = 1.0 / 240.0
#: physics steps between two stillness checks while settling
CHECK_EVERY = 4
#: steps always run after a release, so a block resting on an edge has time to start tipping
MIN_SETTLE_STEPS = 24
#: at most this many steps per settle (one simulated second)
MAX_SETTLE_STEPS = 240
STILL_LINEAR = 2e-3
STILL_ANGULAR = 2e-2
#: a block that moved less than this while settling is put back where it was loaded, so
#: that solver jitter does not accumulate over a plan
SNAP_DISTANCE = 1e-3

_PARK_Z = 50.0

#: the camera's field of view (degrees) and its near and far planes (metres)
_FOV, _NEAR, _FAR = 50.0, 0.05, 20.0
#: a label's point is hidden when the image shows something this much nearer (metres)
#: there; a point inside an object (a block's centre) is nearer than that to its surface
HIDDEN = 0.08
#: a robot's name stands this far above its hand, clear of the gripper
NAME_ABOVE_HAND = np.array([0.0, 0.0, 0.12])

#: block i in a state (objects sorted by name) is drawn in colour i
BLOCK_COLORS = (
    (0.90, 0.20, 0.20, 1.0),
    (0.20, 0.45, 0.90, 1.0),
    (0.20, 0.75, 0.30, 1.0),
    (0.95, 0.75, 0.10, 1.0),
    (0.65, 0.30, 0.85, 1.0),
    (0.10, 0.80, 0.85, 1.0),
    (0.95, 0.50, 0.10, 1.0),
    (0.55, 0.35, 0.20, 1.0),
)


@dataclass(frozen=True)
class Label:
    """An object's name and the point in the world that it labels; ``always`` draws it even
    where something nearer hides the point (a robot's arm over it, seen from above)."""

    name: str
    point: Vec
    side: Side = "above"
    always: bool = False


@dataclass(frozen=True)
class Camera:
    """Where the TinyRenderer looks from: PyBullet's target point, distance, yaw and pitch
    (degrees, z up), and the image's (width, height) in pixels."""

    target: Vec
    distance: float
    yaw: float
    pitch: float
    size: tuple[int, int] = (480, 360)

    def view(self) -> list[float]:
        """The view matrix, column-major as PyBullet gives it."""
        return list(
            p.computeViewMatrixFromYawPitchRoll(
                list(self.target), self.distance, self.yaw, self.pitch, 0.0, 2
            )
        )

    def projection(self) -> list[float]:
        """The projection matrix, column-major."""
        width, height = self.size
        return list(p.computeProjectionMatrixFOV(_FOV, width / height, _NEAR, _FAR))

    def tag(self, label: Label, depth: np.ndarray) -> Tag | None:
        """The label's name at the pixel of its point, or None when the point lies outside
        the image or (unless the label is ``always`` drawn), by the depth buffer ``depth``
        of the camera's image, behind something more than :data:`HIDDEN` nearer than it."""
        view = np.reshape(self.view(), (4, 4)).T
        eye = view @ np.array([*label.point, 1.0])
        clip = np.reshape(self.projection(), (4, 4)).T @ eye
        if clip[3] <= 0:
            return None
        x, y = clip[:2] / clip[3]
        width, height = self.size
        col, row = (x + 1) / 2 * width, (1 - y) / 2 * height
        if not (0 <= col < width and 0 <= row < height):
            return None
        buffer = float(depth[int(row), int(col)])
        nearest = _FAR * _NEAR / (_FAR - (_FAR - _NEAR) * buffer)  # OpenGL's depth, linear
        if nearest < -eye[2] - HIDDEN and not label.always:
            return None
        return Tag(label.name, (col, row), label.side)


class Scene:
    """A PyBullet world in DIRECT mode (or GUI when asked for) with gravity and a fixed step."""

    def __init__(self, block_half: float, gui: bool = False) -> None:
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet could not connect (GUI needs a display)")
        cid = self.client
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=cid)
        p.setGravity(0.0, 0.0, -9.81, physicsClientId=cid)
        p.setTimeStep(TIME_STEP, physicsClientId=cid)
        p.setPhysicsEngineParameter(
            deterministicOverlappingPairs=1, numSubSteps=0, physicsClientId=cid
        )
        self.block_half = block_half
        self._block_shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[block_half] * 3, physicsClientId=cid
        )
        self._blocks: list[int] = []
        self._active = 0
        self._loaded: list[Array] = []

    # -- static scenery -------------------------------------------------------------------

    def add_box(
        self,
        half_extents: Vec,
        position: Vec,
        rgba: Sequence[float],
        yaw: float = 0.0,
        collide: bool = True,
    ) -> int:
        """A static box (a table, a wall); ``collide=False`` makes it scenery only."""
        cid = self.client
        col = (
            p.createCollisionShape(p.GEOM_BOX, halfExtents=half_extents, physicsClientId=cid)
            if collide
            else -1
        )
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba, physicsClientId=cid
        )
        orn = p.getQuaternionFromEuler([0.0, 0.0, yaw])
        return int(p.createMultiBody(0.0, col, vis, position, orn, physicsClientId=cid))

    def add_cylinder(
        self,
        radius: float,
        height: float,
        position: Vec,
        rgba: Sequence[float],
        collide: bool = True,
    ) -> int:
        """A static upright cylinder, for the dial's pedestal and knob."""
        cid = self.client
        col = (
            p.createCollisionShape(
                p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=cid
            )
            if collide
            else -1
        )
        vis = p.createVisualShape(
            p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=rgba, physicsClientId=cid
        )
        return int(p.createMultiBody(0.0, col, vis, position, physicsClientId=cid))

    def move_body(self, body: int, position: Vec, yaw: float = 0.0) -> None:
        orn = p.getQuaternionFromEuler([0.0, 0.0, yaw])
        p.resetBasePositionAndOrientation(body, position, orn, physicsClientId=self.client)

    def recolor(self, body: int, rgba: Sequence[float]) -> None:
        p.changeVisualShape(body, -1, rgbaColor=rgba, physicsClientId=self.client)

    # -- blocks ---------------------------------------------------------------------------

    @property
    def blocks(self) -> list[int]:
        """Body ids of the blocks in use, in the order they were loaded."""
        return self._blocks[: self._active]

    def load_blocks(self, positions: Sequence[Vec]) -> None:
        """Put block i at ``positions[i]``, axis-aligned and at rest; park the others."""
        cid = self.client
        while len(self._blocks) < len(positions):
            rgba = BLOCK_COLORS[len(self._blocks) % len(BLOCK_COLORS)]
            vis = p.createVisualShape(
                p.GEOM_BOX, halfExtents=[self.block_half] * 3, rgbaColor=rgba, physicsClientId=cid
            )
            body = p.createMultiBody(
                0.1, self._block_shape, vis, [0, 0, _PARK_Z], physicsClientId=cid
            )
            p.changeDynamics(
                body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid
            )
            self._blocks.append(body)
        for i, body in enumerate(self._blocks):
            # Far apart first: the next collision detection drops every block manifold.
            p.resetBasePositionAndOrientation(
                body, [10.0 * i, 0.0, _PARK_Z], [0, 0, 0, 1], physicsClientId=cid
            )
            p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=cid)
            active = i < len(positions)
            p.setCollisionFilterGroupMask(
                body, -1, 1 if active else 0, 1 if active else 0, physicsClientId=cid
            )
        p.performCollisionDetection(physicsClientId=cid)
        self._active = len(positions)
        self._loaded = [np.asarray(x, dtype=float).copy() for x in positions]
        for body, pos in zip(self.blocks, self._loaded, strict=True):
            p.resetBasePositionAndOrientation(body, pos, [0, 0, 0, 1], physicsClientId=cid)

    def block_position(self, i: int) -> Array:
        pos, _ = p.getBasePositionAndOrientation(self._blocks[i], physicsClientId=self.client)
        return np.array(pos, dtype=float)

    def place_block(self, i: int, position: Vec) -> None:
        """Teleport block i (a held block follows the hand this way), keeping it upright."""
        p.resetBasePositionAndOrientation(
            self._blocks[i], position, [0, 0, 0, 1], physicsClientId=self.client
        )
        self._loaded[i] = np.asarray(position, dtype=float).copy()

    def penetrates(self, body: int, others: Sequence[int], link: int | None = None) -> bool:
        """True when ``body`` (or one of its links) overlaps any of ``others`` by > 0.1 mm."""
        cid = self.client
        for other in others:
            kwargs = {} if link is None else {"linkIndexA": link}
            points = p.getClosestPoints(body, other, 0.0, physicsClientId=cid, **kwargs)
            if any(pt[8] < -1e-4 for pt in points):
                return True
        return False

    def settle(self) -> int:
        """Step until every block is still (or the step budget is spent); return the steps.

        Blocks that barely moved are put back exactly where they were loaded.
        """
        cid = self.client
        steps = 0
        while steps < MAX_SETTLE_STEPS:
            for _ in range(CHECK_EVERY):
                p.stepSimulation(physicsClientId=cid)
            steps += CHECK_EVERY
            if steps >= MIN_SETTLE_STEPS and self._still():
                break
        for i, body in enumerate(self.blocks):
            pos = self.block_position(i)
            if np.linalg.norm(pos - self._loaded[i]) < SNAP_DISTANCE:
                p.resetBasePositionAndOrientation(
                    body, self._loaded[i], [0, 0, 0, 1], physicsClientId=cid
                )
        return steps

    def _still(self) -> bool:
        for body in self.blocks:
            lin, ang = p.getBaseVelocity(body, physicsClientId=self.client)
            if max(map(abs, lin)) > STILL_LINEAR or max(map(abs, ang)) > STILL_ANGULAR:
                return False
        return True

    # -- camera ---------------------------------------------------------------------------

    def image(self, camera: Camera, labels: Sequence[Label] = ()) -> np.ndarray:
        """An RGB image (height, width, 3) uint8 from the TinyRenderer, which needs no
        display, with the name of each of ``labels`` the camera sees drawn by its point."""
        width, height = camera.size
        _, _, rgba, depth, _ = p.getCameraImage(
            width,
            height,
            camera.view(),
            camera.projection(),
            renderer=p.ER_TINY_RENDERER,
            lightDirection=[0.5, 0.3, 1.0],
            shadow=0,
            physicsClientId=self.client,
        )
        image = np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]
        depth = np.reshape(depth, (height, width))
        tags = [camera.tag(label, depth) for label in labels]
        return draw_names(image, [t for t in tags if t is not None])

    def block_labels(self, blocks: Sequence[Object], side: Side = "right") -> list[Label]:
        """A label at the centre of each block in use (``blocks`` in scene order)."""
        return [Label(b.name, self.block_position(i), side) for i, b in enumerate(blocks)]

    def close(self) -> None:
        if self.client >= 0 and p.isConnected(self.client):
            p.disconnect(self.client)
        self.client = -1
