"""The contract every domain meets, and the seeded task streams all domains share.

A domain owns its simulator, controllers, task sampler, scripted demonstrator, the expert's
interpretations of its predicates and its hand-written reference operators. The learner is
only ever handed the parts it may see (see :mod:`apl.expert`); the expert's interpretations
are reached through :meth:`Domain.expert_interpretation`, which only the expert calls.
"""

from __future__ import annotations

import zlib
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from apl.abstraction import Interpretation
from apl.operators import Operator
from apl.structs import Action, Controller, Object, Predicate, State, Task, Type

SPLITS = ("demo", "explore", "test")


def split_rng(seed: int, split: str) -> np.random.Generator:
    """An independent generator per (seed, split), so the three task streams never overlap."""
    if split not in SPLITS:
        raise ValueError(f"unknown task split {split!r}; choose one of {', '.join(SPLITS)}")
    return np.random.default_rng(np.random.SeedSequence([seed, zlib.crc32(split.encode())]))


class Domain(ABC):
    """A continuous, object-centric world with its expert and reference abstractions."""

    name: ClassVar[str]
    #: steps per exploration episode (the paper's h)
    horizon: ClassVar[int]
    #: steps an evaluation task may take before it counts as failed
    max_eval_steps: ClassVar[int] = 100
    #: each predicate's meaning in words, one line, by the predicate's name, for a person
    #: who answers as the expert (:mod:`apl.human`); ``{0}``, ``{1}``, ... stand for the
    #: atom's arguments. A domain that gives none leaves the person the features only.
    predicate_meanings: ClassVar[Mapping[str, str]] = MappingProxyType({})

    @property
    @abstractmethod
    def types(self) -> tuple[Type, ...]: ...

    @property
    @abstractmethod
    def predicates(self) -> tuple[Predicate, ...]: ...

    @property
    @abstractmethod
    def controllers(self) -> tuple[Controller, ...]: ...

    @abstractmethod
    def simulate(self, state: State, action: Action) -> State:
        """The deterministic transition function f(state, action): a new state."""

    @abstractmethod
    def sample_task(self, split: str, rng: np.random.Generator) -> Task:
        """One task of the given split, drawn with ``rng``."""

    @abstractmethod
    def demonstrate(self, task: Task) -> list[Action]:
        """A scripted plan that reaches the task's goal according to the expert."""

    @abstractmethod
    def expert_interpretation(self) -> Interpretation:
        """The expert's ground-truth interpretations. Only :mod:`apl.expert` calls this."""

    @abstractmethod
    def reference_operators(self) -> list[Operator]:
        """Hand-written operators and samplers over the expert's interpretations."""

    def render(self, state: State) -> np.ndarray:
        """An RGB image of the state, shape (height, width, 3), dtype uint8."""
        raise NotImplementedError(f"domain {self.name} has no renderer")

    def rng_state(self) -> dict[str, Any] | None:
        """The state of any generator the simulator draws from (noisy domains), so that a
        checkpoint can hold it; None for a deterministic simulator."""
        return None

    def set_rng_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`rng_state` returned."""
        return None

    def close(self) -> None:
        """Release simulator resources (a PyBullet client, for instance)."""
        return None

    def sample_tasks(self, split: str, n: int, seed: int) -> list[Task]:
        """The first ``n`` tasks of the seeded stream for ``split``."""
        rng = split_rng(seed, split)
        return [self.sample_task(split, rng) for _ in range(n)]

    def predicate(self, name: str) -> Predicate:
        return _by_name(self.predicates, name, "predicate", self.name)

    def controller(self, name: str) -> Controller:
        return _by_name(self.controllers, name, "controller", self.name)

    def type(self, name: str) -> Type:
        return _by_name(self.types, name, "type", self.name)

    def task_to_json(self, task: Task) -> dict[str, Any]:
        return {
            "objects": {o.name: o.type.name for o in task.objects},
            "init": task.init.to_json(),
            "goal": [[a.predicate.name, *[o.name for o in a.objects]] for a in sorted(task.goal)],
        }

    def task_from_json(self, data: dict[str, Any]) -> Task:
        try:
            objects = [Object(n, self.type(t)) for n, t in data["objects"].items()]
            init = State.from_json(data["init"], objects)
            by_name = {o.name: o for o in objects}
            goal = frozenset(
                self.predicate(p)(*[by_name[n] for n in args]) for p, *args in data["goal"]
            )
        except KeyError as err:
            raise ValueError(f"task for domain {self.name} is missing {err}") from None
        return Task(init, goal)


def _by_name(items: Sequence[Any], name: str, kind: str, domain: str) -> Any:
    for item in items:
        if item.name == name:
            return item
    names = ", ".join(i.name for i in items)
    raise KeyError(f"domain {domain} has no {kind} {name!r}; it has {names}")
