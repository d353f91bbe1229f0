"""The Franka Panda from pybullet_data, moved kinematically with inverse kinematics.

The arm never takes part in the physics: its links collide with nothing during
``stepSimulation`` and it is posed with ``resetJointState``. Collisions that matter (the
open fingers against a neighbouring block, the hand against a tower) are tested explicitly
with :meth:`Panda.touches` at the poses where a controller grasps or releases, and a
controller whose pose is unreachable or in collision fails without changing the state.

Inverse kinematics always starts from the same rest configuration, so the joint solution
for a target is the same whatever the arm did before. A target beyond the arm's span (the
summed lengths of its links from the shoulder to the grasp point) is refused before inverse
kinematics runs: no pose reaches it. Evaluating a Two Rooms run whose learned TurnOnDial
did not need the robot at the dial, 15,564 of 16,028 turns missed the knob, most from the
other room, and their four rounds of inverse kinematics each were half the simulation's
time (docs/notes/2026-12-21-performance-s18-evaluation-shortcuts.md).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pybullet as p

from apl.structs import Array

from .scene import Scene, Vec

ARM_JOINTS = tuple(range(7))
FINGER_JOINTS = (9, 10)
HAND_LINK = 8
#: the point between the fingertips that a grasp centres on a block
GRASP_LINK = 11
GRIPPER_LINKS = (HAND_LINK, *FINGER_JOINTS)
FINGERS_OPEN = 0.04
#: a configuration with the hand pointing down over the table, the IK seed and null-space goal
REST = (0.0, -0.4, 0.0, -2.4, 0.0, 2.0, np.pi / 4)
#: a reached pose further than this from its target counts as an IK failure
REACH_TOLERANCE = 1e-3
_IK_ROUNDS = 4
_IK_GOOD = 1e-4
#: the first revolute joint's origin stays put whatever the joints do: the span's centre
_SHOULDER_LINK = 0
#: added to the measured span, which pybullet's single-precision frames round
_SPAN_MARGIN = 1e-4


class Panda:
    """A fixed-base Panda whose base can be moved (Two Rooms puts it on a mobile base)."""

    def __init__(self, scene: Scene, base: Vec = (0.0, 0.0, 0.0), yaw: float = 0.0):
        self.scene = scene
        cid = scene.client
        self.body = p.loadURDF(
            "franka_panda/panda.urdf", list(base), useFixedBase=True, physicsClientId=cid
        )
        for link in range(-1, p.getNumJoints(self.body, physicsClientId=cid)):
            p.setCollisionFilterGroupMask(self.body, link, 0, 0, physicsClientId=cid)
        infos = [p.getJointInfo(self.body, j, physicsClientId=cid) for j in ARM_JOINTS]
        self._lower = [float(i[8]) for i in infos]
        self._upper = [float(i[9]) for i in infos]
        self._ranges = [u - lo for lo, u in zip(self._lower, self._upper, strict=True)]
        self._span = self._measure_span() + _SPAN_MARGIN
        self._shoulder = np.zeros(3)
        self.set_base(base, yaw)

    def _measure_span(self) -> float:
        """The summed distances between successive link frames from the shoulder to the
        grasp point: each is fixed in its parent link, so no pose puts the grasp point
        further than this from the shoulder (triangle inequality)."""
        cid = self.scene.client
        chain = [GRASP_LINK]
        while chain[-1] != _SHOULDER_LINK:
            chain.append(int(p.getJointInfo(self.body, chain[-1], physicsClientId=cid)[16]))
        frames = [
            np.array(
                p.getLinkState(self.body, k, computeForwardKinematics=True, physicsClientId=cid)[4]
            )
            for k in chain
        ]
        return float(sum(np.linalg.norm(a - b) for a, b in itertools.pairwise(frames)))

    def set_base(self, position: Vec, yaw: float) -> None:
        self.scene.move_body(self.body, position, yaw)
        state = p.getLinkState(
            self.body,
            _SHOULDER_LINK,
            computeForwardKinematics=True,
            physicsClientId=self.scene.client,
        )
        self._shoulder = np.array(state[4], dtype=float)

    def set_joints(self, joints: Sequence[float]) -> None:
        for j, q in zip(ARM_JOINTS, joints, strict=True):
            p.resetJointState(self.body, j, q, physicsClientId=self.scene.client)

    def set_fingers(self, width: float) -> None:
        """Each finger's distance from the centre line (the symmetric finger joint)."""
        for j in FINGER_JOINTS:
            p.resetJointState(self.body, j, width, physicsClientId=self.scene.client)

    def grasp_position(self) -> Array:
        state = p.getLinkState(
            self.body, GRASP_LINK, computeForwardKinematics=True, physicsClientId=self.scene.client
        )
        return np.array(state[4], dtype=float)

    def reach(self, target: Vec, yaw: float = 0.0) -> bool:
        """Pose the arm so the grasp point is at ``target`` with the hand pointing down and
        the fingers opening along the world y axis turned by ``yaw``, inside the joint
        limits. False when the best solution misses by more than REACH_TOLERANCE; at once,
        arm unmoved, when the target is beyond the arm's span."""
        goal = np.asarray(target, dtype=float)
        if float(np.linalg.norm(goal - self._shoulder)) > self._span + REACH_TOLERANCE:
            return False
        self.set_joints(REST)
        down = p.getQuaternionFromEuler([np.pi, 0.0, yaw])
        error = np.inf
        for _ in range(_IK_ROUNDS):
            joints = p.calculateInverseKinematics(
                self.body,
                GRASP_LINK,
                goal.tolist(),
                down,
                lowerLimits=self._lower,
                upperLimits=self._upper,
                jointRanges=self._ranges,
                restPoses=list(REST),
                maxNumIterations=50,
                residualThreshold=1e-6,
                physicsClientId=self.scene.client,
            )
            arm = np.clip(joints[: len(ARM_JOINTS)], self._lower, self._upper)
            self.set_joints(arm)
            error = float(np.linalg.norm(self.grasp_position() - goal))
            if error < _IK_GOOD:
                break
        return error <= REACH_TOLERANCE

    def touches(self, bodies: Sequence[int]) -> bool:
        """True when the hand or a finger overlaps any of ``bodies``."""
        return any(self.scene.penetrates(self.body, bodies, link) for link in GRIPPER_LINKS)
