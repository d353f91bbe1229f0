"""The PyBullet world shared by the Blocks and Two Rooms domains.

``scene`` holds the client, static boxes and the pool of dynamic blocks; ``panda`` the arm
and its inverse kinematics; ``tabletop`` the block types, predicates, controllers and
expert both domains share; ``manipulation`` the Pick / Stack / PutOnTable physics;
``towers`` the scripted tower builder and reference operators; ``render`` the images and
GIFs of plans; ``domain`` the base class of the two domains (their world, simulation,
round trip, rendering and demonstrations).
"""

from .manipulation import TabletopArm
from .panda import Panda
from .scene import Scene

__all__ = ["Panda", "Scene", "TabletopArm"]
