"""Images of states and animations of plans, for any domain that renders.

``plan_states`` simulates a plan: the state before it and after every action, which
``plan_frames`` renders; domains name their objects in each image (:mod:`apl.pictures`);
``save_gif`` writes frames as an animated GIF and ``save_png`` one image, both with Pillow
(already installed as a dependency of matplotlib). The ``apl render`` command calls these.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from PIL import Image

from apl.domain import Domain
from apl.structs import Action, State


def plan_states(domain: Domain, state: State, actions: Sequence[Action]) -> list[State]:
    """``state`` and the state after each action of ``actions``, simulated in turn."""
    states = [state]
    for action in actions:
        states.append(domain.simulate(states[-1], action))
    return states


def plan_frames(domain: Domain, state: State, actions: Sequence[Action]) -> list[np.ndarray]:
    """Render ``state`` and the state after each action of ``actions``, simulated in turn."""
    return [domain.render(s) for s in plan_states(domain, state, actions)]


def save_png(image: np.ndarray, path: str | Path) -> None:
    """Write an (H, W, 3) uint8 image as a PNG."""
    Image.fromarray(_checked(image)).save(path, format="PNG")


def save_gif(
    frames: Sequence[np.ndarray], path: str | Path, seconds_per_frame: float = 0.7
) -> None:
    """Write frames as a looping GIF; the last frame is held three times as long."""
    if not frames:
        raise ValueError("save_gif needs at least one frame")
    images = [Image.fromarray(_checked(f)) for f in frames]
    ms = int(seconds_per_frame * 1000)
    durations = [ms] * (len(images) - 1) + [3 * ms]
    images[0].save(
        path,
        format="GIF",
        save_all=True,
        append_images=images[1:],
        duration=durations,
        loop=0,
    )


def _checked(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {image.shape} {image.dtype}")
    return image
