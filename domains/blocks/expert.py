"""The expert's interpretations of Blocks' predicates (defined in the shared tabletop model).

See :mod:`apl.domains.pybullet_world.tabletop` for what each predicate means.
"""

from __future__ import annotations

from apl.abstraction import Interpretation
from apl.domains.pybullet_world.tabletop import UNIT_FINGERS, FingerFeature

from .world import SYMBOLS


def interpretation(fingers: FingerFeature = UNIT_FINGERS) -> Interpretation:
    """The expert's interpretation for states whose ``fingers`` feature is ``fingers``."""
    return SYMBOLS.interpretation(fingers)
