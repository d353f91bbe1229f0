"""What Blocks and Two Rooms share as domains: one PyBullet world per instance.

A domain here is its world (the scene that simulates, round-trips and renders states)
plus what the world does not know: the task distribution, the demonstrator, the expert
and the reference operators, which each subclass supplies.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import Protocol

import numpy as np

from apl.domain import Domain
from apl.structs import Action, State, Task


class PyBulletWorld(Protocol):
    """The scene of one domain instance, as :class:`PyBulletDomain` uses it."""

    def simulate(self, state: State, action: Action) -> State: ...

    def roundtrip(self, state: State) -> State: ...

    def render(self, state: State) -> np.ndarray: ...

    def close(self) -> None: ...


class PyBulletDomain(Domain):
    """A domain whose states are simulated in its own PyBullet client (``gui=True`` shows
    it). Subclasses build the world in :meth:`make_world` and script the demonstrator in
    :meth:`demonstration`."""

    def __init__(self, gui: bool = False) -> None:
        self._world = self.make_world(gui)

    @abstractmethod
    def make_world(self, gui: bool) -> PyBulletWorld: ...

    @abstractmethod
    def demonstration(self, task: Task) -> tuple[list[Action], bool]:
        """The demonstrator's actions for ``task``, and whether they reach its goal."""

    def demonstrate(self, task: Task) -> list[Action]:
        return self.demonstration(task)[0]

    def simulate(self, state: State, action: Action) -> State:
        return self._world.simulate(state, action)

    def roundtrip(self, state: State) -> State:
        """Load ``state`` into the PyBullet world and read it back (see check_domain)."""
        return self._world.roundtrip(state)

    def render(self, state: State) -> np.ndarray:
        return self._world.render(state)

    def close(self) -> None:
        self._world.close()
