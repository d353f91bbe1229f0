"""STRIPS operators with controllers and samplers, and their groundings.

An :class:`Operator` is the symbolic half of an abstract action (parameters, preconditions,
add and delete effects) tied to a controller: ``controller_args`` says which of the
operator's parameters fill the controller's object slots. The sampler proposes the
controller's continuous parameters; it is not part of an operator's identity, so two
operators with the same symbols and different samplers compare equal.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from apl.structs import (
    Action,
    Array,
    Controller,
    GroundAtom,
    LiftedAtom,
    Object,
    State,
    Variable,
)


class Sampler(Protocol):
    """Proposes continuous controller parameters for a ground operator in a state.

    ``objects`` are the operator's arguments in parameter order. The result must lie
    within the controller's bounds (apl clips it there anyway).
    """

    def __call__(
        self, state: State, objects: Sequence[Object], rng: np.random.Generator
    ) -> Array: ...


@dataclass(frozen=True)
class Operator:
    """A lifted STRIPS operator with its controller and sampler."""

    name: str
    parameters: tuple[Variable, ...]
    preconditions: frozenset[LiftedAtom]
    add_effects: frozenset[LiftedAtom]
    delete_effects: frozenset[LiftedAtom]
    controller: Controller
    controller_args: tuple[Variable, ...]
    sampler: Sampler | None = field(default=None, compare=False, hash=False, repr=False)

    def __post_init__(self) -> None:
        params = set(self.parameters)
        if len(params) != len(self.parameters):
            raise ValueError(f"operator {self.name}: repeated parameter names")
        for atom in self.preconditions | self.add_effects | self.delete_effects:
            stray = [v.name for v in atom.variables if v not in params]
            if stray:
                raise ValueError(
                    f"operator {self.name}: atom {atom} uses {', '.join(stray)}, "
                    "which is not a parameter"
                )
        stray = [v.name for v in self.controller_args if v not in params]
        if stray:
            raise ValueError(
                f"operator {self.name}: controller argument(s) {', '.join(stray)} "
                "are not parameters"
            )
        if tuple(v.type for v in self.controller_args) != self.controller.types:
            raise ValueError(
                f"operator {self.name}: controller {self.controller.name} takes types "
                f"{[t.name for t in self.controller.types]}, got "
                f"{[v.type.name for v in self.controller_args]}"
            )

    def ground(self, objects: Sequence[Object]) -> GroundOperator:
        if len(objects) != len(self.parameters):
            raise ValueError(
                f"operator {self.name} takes {len(self.parameters)} object(s), got {len(objects)}"
            )
        sub: dict[Variable, Object] = {}
        for var, obj in zip(self.parameters, objects, strict=True):
            if obj.type != var.type:
                raise ValueError(
                    f"operator {self.name}: {var.name} needs a {var.type.name}, "
                    f"got {obj.name} ({obj.type.name})"
                )
            sub[var] = obj
        return GroundOperator(
            operator=self,
            objects=tuple(objects),
            preconditions=frozenset(a.ground(sub) for a in self.preconditions),
            add_effects=frozenset(a.ground(sub) for a in self.add_effects),
            delete_effects=frozenset(a.ground(sub) for a in self.delete_effects),
        )

    def with_sampler(self, sampler: Sampler | None) -> Operator:
        return Operator(
            self.name,
            self.parameters,
            self.preconditions,
            self.add_effects,
            self.delete_effects,
            self.controller,
            self.controller_args,
            sampler,
        )

    def __repr__(self) -> str:
        params = ", ".join(f"{v.name}: {v.type.name}" for v in self.parameters)
        ctrl = ", ".join(v.name for v in self.controller_args)
        return (
            f"Operator {self.name}({params})\n"
            f"  pre: {sorted(self.preconditions)}\n"
            f"  add: {sorted(self.add_effects)}\n"
            f"  del: {sorted(self.delete_effects)}\n"
            f"  controller: {self.controller.name}({ctrl})"
        )


@dataclass(frozen=True)
class GroundOperator:
    """An operator with its parameters bound to objects."""

    operator: Operator
    objects: tuple[Object, ...]
    preconditions: frozenset[GroundAtom]
    add_effects: frozenset[GroundAtom]
    delete_effects: frozenset[GroundAtom]

    @property
    def name(self) -> str:
        return self.operator.name

    def applicable(self, atoms: frozenset[GroundAtom]) -> bool:
        return self.preconditions <= atoms

    def apply(self, atoms: frozenset[GroundAtom]) -> frozenset[GroundAtom]:
        """The abstract transition: delete effects removed, then add effects added."""
        return (atoms - self.delete_effects) | self.add_effects

    def controller_objects(self) -> tuple[Object, ...]:
        sub = dict(zip(self.operator.parameters, self.objects, strict=True))
        return tuple(sub[v] for v in self.operator.controller_args)

    def sample_action(self, state: State, rng: np.random.Generator) -> Action:
        """Draw controller parameters from the sampler, clipped to the controller's bounds."""
        ctrl = self.operator.controller
        if self.operator.sampler is None:
            params = rng.uniform(ctrl.low, ctrl.high)
        else:
            params = np.asarray(self.operator.sampler(state, self.objects, rng), dtype=float)
        params = params.reshape(-1)
        if not np.isfinite(params).all():  # a plugin sampler's NaN or inf: bounded, not passed on
            params = np.nan_to_num(params)
        params = np.clip(params, ctrl.low, ctrl.high)
        return ctrl.action(self.controller_objects(), params.tolist())

    def __repr__(self) -> str:
        return f"{self.operator.name}({', '.join(o.name for o in self.objects)})"


def typed_tuples(
    types: Sequence[object], objects: Iterable[Object]
) -> Iterator[tuple[Object, ...]]:
    """All tuples of distinct objects whose types match ``types``, in a deterministic order."""
    by_type: dict[object, list[Object]] = {}
    for obj in sorted(objects):
        by_type.setdefault(obj.type, []).append(obj)
    pools = [by_type.get(t, []) for t in types]
    for combo in itertools.product(*pools):
        if len(set(combo)) == len(combo):
            yield combo


def ground_operators(
    operators: Iterable[Operator], objects: Iterable[Object]
) -> list[GroundOperator]:
    """Every grounding of every operator over distinct objects."""
    objs = sorted(objects)
    return [
        op.ground(combo)
        for op in operators
        for combo in typed_tuples([v.type for v in op.parameters], objs)
    ]


def operators_by_name(operators: Iterable[Operator]) -> Mapping[str, Operator]:
    table: dict[str, Operator] = {}
    for op in operators:
        if op.name in table:
            raise ValueError(f"two operators are named {op.name!r}")
        table[op.name] = op
    return table
