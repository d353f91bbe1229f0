"""PickPlace1D: pick blocks and place them to cover targets on a line (the paper's appendix)."""

from __future__ import annotations

from types import MappingProxyType
from typing import Any

import numpy as np

from apl.abstraction import Interpretation
from apl.domain import Domain
from apl.operators import Operator
from apl.structs import Action, Controller, Predicate, State, Task, Type

from . import expert, reference, world
from .world import BLOCK, COVERS, HAND_EMPTY, HOLDING, PICK_PLACE, ROBOT, TARGET, TARGETS


class PickPlace1D(Domain):
    """The PickPlace1D domain. ``transition_noise`` perturbs placed blocks by N(0, sigma)."""

    name = "pickplace1d"
    horizon = 3
    predicate_meanings = MappingProxyType(
        {
            "Covers": "block {0} is down (held=0) and spans target {1}: {0}'s pose ± width/2 "
            "contains {1}'s (a pose is a centre)",
            "Holding": "robot {0}'s hand is closed (fingers=0) on block {1} (held=1)",
            "HandEmpty": "robot {0}'s fingers are open (fingers=1): it holds no block",
        }
    )

    def __init__(self, transition_noise: float = 0.0, noise_seed: int = 0) -> None:
        if transition_noise < 0:
            raise ValueError(f"transition_noise must be >= 0, got {transition_noise}")
        self.transition_noise = transition_noise
        self._noise_rng = np.random.default_rng(noise_seed)

    @property
    def types(self) -> tuple[Type, ...]:
        return (BLOCK, TARGET, ROBOT)

    @property
    def predicates(self) -> tuple[Predicate, ...]:
        return (COVERS, HOLDING, HAND_EMPTY)

    @property
    def controllers(self) -> tuple[Controller, ...]:
        return (PICK_PLACE,)

    def simulate(self, state: State, action: Action) -> State:
        return world.simulate(state, action, self.transition_noise, self._noise_rng)

    def rng_state(self) -> dict[str, Any] | None:
        return dict(self._noise_rng.bit_generator.state) if self.transition_noise > 0 else None

    def set_rng_state(self, state: dict[str, Any]) -> None:
        self._noise_rng.bit_generator.state = state

    def sample_task(self, split: str, rng: np.random.Generator) -> Task:
        while True:
            task = world.sample_task(rng)
            if self._demo(task)[1]:
                return task

    def demonstrate(self, task: Task) -> list[Action]:
        return self._demo(task)[0]

    def _demo(self, task: Task) -> tuple[list[Action], bool]:
        """Script: put down what is held (on its goal target if it has one), then pick each
        goal block at its centre and place it centred on its target."""
        state = task.init
        plan: list[Action] = []
        pairs = sorted((a.objects[0], a.objects[1]) for a in task.goal)
        goal_targets = {t for _, t in pairs}

        def attempt(x: float) -> bool:
            nonlocal state
            action = PICK_PLACE.action((), [float(np.clip(x, 0.0, 1.0))])
            nxt = world.simulate(state, action)
            if nxt.allclose(state):
                return False
            plan.append(action)
            state = nxt
            return True

        held = world.held_block(state)
        if held is not None:
            targets = [t for b, t in pairs if b == held]
            targets += [t for t in TARGETS if t not in goal_targets]
            offset = state[world.ROBOT_OBJ][0] - state[held][0]
            if not any(attempt(_place_x(state[t], offset)) for t in targets):
                return plan, False
        for block, target in pairs:
            if expert.covers(state, (block, target)):
                continue
            if not (attempt(state[block][0]) and attempt(state[target][0])):
                return plan, False
        interp = expert.interpretation()
        ok = all(interp[a.predicate](state, [a.objects])[0] for a in task.goal)
        return plan, bool(ok)

    def expert_interpretation(self) -> Interpretation:
        return expert.interpretation()

    def reference_operators(self) -> list[Operator]:
        return reference.operators()

    def render(self, state: State) -> np.ndarray:
        from .render import render_state  # PyBullet is imported only when drawing

        return render_state(state)


def _place_x(target: np.ndarray, offset: float) -> float:
    """Where to put the hand so the held block lands as centred on the target as allowed."""
    reach = target[1] * world.PLACE_REGION
    return float(np.clip(target[0] + offset, target[0] - reach, target[0] + reach))


__all__ = ["PickPlace1D"]
