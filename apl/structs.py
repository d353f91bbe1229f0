"""The core model: types, objects, states, predicates, atoms, controllers, actions, tasks.

Everything here is a small immutable value, hashable where it is used as a key, so that
abstract states can be plain ``frozenset``s of ground atoms and operators can be compared
up to renaming. The one mutable-looking value, :class:`State`, is treated as immutable by
convention: every function that "changes" a state returns a copy.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

_IDENTIFIER = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def _check_identifier(kind: str, name: str) -> None:
    if not _IDENTIFIER.match(name):
        raise ValueError(
            f"{kind} name {name!r} is not an identifier: use letters, digits and '_', "
            "starting with a letter"
        )


@dataclass(frozen=True)
class Type:
    """An object type: a name and the names of the features every object of it has."""

    name: str
    feature_names: tuple[str, ...]

    def __post_init__(self) -> None:
        _check_identifier("type", self.name)

    @property
    def dim(self) -> int:
        return len(self.feature_names)

    def feature_index(self, feature: str) -> int:
        try:
            return self.feature_names.index(feature)
        except ValueError:
            raise KeyError(
                f"type {self.name!r} has no feature {feature!r}; its features are "
                f"{', '.join(self.feature_names)}"
            ) from None


@dataclass(frozen=True, order=True)
class Object:
    """A named object of a type. Objects order by name, so groundings are deterministic."""

    name: str
    type: Type = field(compare=False)

    def __post_init__(self) -> None:
        _check_identifier("object", self.name)

    def __hash__(self) -> int:
        return hash(self.name)

    def __repr__(self) -> str:
        return self.name


@dataclass(frozen=True)
class Variable:
    """A typed placeholder in a lifted atom or operator; its name starts with '?'."""

    name: str
    type: Type

    def __post_init__(self) -> None:
        if not self.name.startswith("?"):
            raise ValueError(f"variable name {self.name!r} must start with '?'")
        _check_identifier("variable", self.name[1:])

    def __repr__(self) -> str:
        return self.name


class State:
    """A continuous state: one feature vector per object.

    States are values: :meth:`copy` is cheap (one array copy per object) and nothing in
    apl mutates a state it did not just copy. ``vec`` gives the concatenated features of
    a tuple of objects, the input of a predicate classifier or sampler.
    """

    __slots__ = ("_data",)

    def __init__(self, data: Mapping[Object, Sequence[float] | Array]) -> None:
        self._data: dict[Object, Array] = {}
        for obj in sorted(data):
            vec = np.asarray(data[obj], dtype=np.float64).reshape(-1)
            if vec.shape[0] != obj.type.dim:
                raise ValueError(
                    f"object {obj.name!r} of type {obj.type.name!r} needs {obj.type.dim} "
                    f"features ({', '.join(obj.type.feature_names)}), got {vec.shape[0]}"
                )
            self._data[obj] = vec

    @property
    def objects(self) -> list[Object]:
        return list(self._data)

    def objects_of(self, type_: Type) -> list[Object]:
        return [o for o in self._data if o.type == type_]

    def __contains__(self, obj: object) -> bool:
        return obj in self._data

    def __getitem__(self, obj: Object) -> Array:
        try:
            return self._data[obj]
        except KeyError:
            raise KeyError(f"state has no object {obj.name!r}") from None

    def __iter__(self) -> Iterator[Object]:
        return iter(self._data)

    def get(self, obj: Object, feature: str) -> float:
        return float(self[obj][obj.type.feature_index(feature)])

    def set(self, obj: Object, feature: str, value: float) -> None:
        """Set one feature in place; only call this on a state you just copied."""
        self[obj][obj.type.feature_index(feature)] = value

    def vec(self, objects: Sequence[Object]) -> Array:
        if not objects:
            return np.zeros(0)
        return np.concatenate([self[o] for o in objects])

    def copy(self) -> State:
        new = State.__new__(State)
        new._data = {o: v.copy() for o, v in self._data.items()}
        return new

    def allclose(self, other: State, atol: float = 1e-9) -> bool:
        """Whether both states have the same objects, each feature within ``atol``.

        ``np.allclose(rtol=0)``'s test (equal infinities are close, NaN is not), written as
        three ufuncs over the concatenated features: lookahead asks this after every
        sampled step (did the action change anything?), where one ``np.allclose`` per
        object costs about 20 times as much
        (docs/notes/2026-12-18-performance-s14-bags-allclose.md).
        """
        if list(self._data) != list(other._data):
            return False
        mine = np.concatenate(list(self._data.values()))
        theirs = np.concatenate(list(other._data.values()))
        return bool(((mine == theirs) | (np.abs(mine - theirs) <= atol)).all())

    def to_json(self) -> dict[str, list[float]]:
        return {o.name: [float(x) for x in v] for o, v in self._data.items()}

    @staticmethod
    def from_json(data: Mapping[str, Sequence[float]], objects: Iterable[Object]) -> State:
        by_name = {o.name: o for o in objects}
        missing = sorted(set(by_name) - set(data))
        if missing:
            raise ValueError(f"state is missing object(s) {', '.join(missing)}")
        unknown = sorted(set(data) - set(by_name))
        if unknown:
            raise ValueError(f"state has unknown object(s) {', '.join(unknown)}")
        return State({by_name[n]: v for n, v in data.items()})

    def __repr__(self) -> str:
        inner = ", ".join(f"{o.name}: {np.round(v, 4).tolist()}" for o, v in self._data.items())
        return f"State({{{inner}}})"


@dataclass(frozen=True)
class Predicate:
    """A predicate's name and argument types. Its meaning (a classifier) lives elsewhere."""

    name: str
    types: tuple[Type, ...]

    def __post_init__(self) -> None:
        _check_identifier("predicate", self.name)

    @property
    def arity(self) -> int:
        return len(self.types)

    def __call__(self, *args: Object) -> GroundAtom:
        return GroundAtom(self, tuple(args))

    def lifted(self, *args: Variable) -> LiftedAtom:
        return LiftedAtom(self, tuple(args))

    def __repr__(self) -> str:
        return self.name


def _check_args(pred: Predicate, args: Sequence[Object | Variable]) -> None:
    if len(args) != pred.arity:
        raise ValueError(f"{pred.name} takes {pred.arity} argument(s), got {len(args)}")
    arg: Object | Variable
    for arg, type_ in zip(args, pred.types, strict=True):
        if arg.type != type_:
            raise ValueError(
                f"{pred.name}: argument {arg.name} has type {arg.type.name}, expected {type_.name}"
            )


@dataclass(frozen=True)
class GroundAtom:
    """A predicate applied to objects, e.g. ``Covers(b0, t0)``."""

    predicate: Predicate
    objects: tuple[Object, ...]

    def __post_init__(self) -> None:
        _check_args(self.predicate, self.objects)

    def __repr__(self) -> str:
        return f"{self.predicate.name}({', '.join(o.name for o in self.objects)})"

    def __lt__(self, other: GroundAtom) -> bool:
        return repr(self) < repr(other)


@dataclass(frozen=True)
class LiftedAtom:
    """A predicate applied to variables, e.g. ``Covers(?block, ?target)``."""

    predicate: Predicate
    variables: tuple[Variable, ...]

    def __post_init__(self) -> None:
        _check_args(self.predicate, self.variables)

    def ground(self, sub: Mapping[Variable, Object]) -> GroundAtom:
        return GroundAtom(self.predicate, tuple(sub[v] for v in self.variables))

    def __repr__(self) -> str:
        return f"{self.predicate.name}({', '.join(v.name for v in self.variables)})"

    def __lt__(self, other: LiftedAtom) -> bool:
        return repr(self) < repr(other)


@dataclass(frozen=True)
class Controller:
    """A parameterised controller: object argument types and box bounds on its parameters."""

    name: str
    types: tuple[Type, ...]
    low: tuple[float, ...]
    high: tuple[float, ...]

    def __post_init__(self) -> None:
        _check_identifier("controller", self.name)
        if len(self.low) != len(self.high):
            raise ValueError(f"controller {self.name}: low and high bounds differ in length")

    @property
    def param_dim(self) -> int:
        return len(self.low)

    def check(self, objects: Sequence[Object], params: Sequence[float]) -> None:
        """Raise a ValueError naming the problem if the arguments do not fit this controller."""
        if len(objects) != len(self.types):
            raise ValueError(
                f"controller {self.name} takes {len(self.types)} object(s), got {len(objects)}"
            )
        for obj, type_ in zip(objects, self.types, strict=True):
            if obj.type != type_:
                raise ValueError(
                    f"controller {self.name}: object {obj.name} has type {obj.type.name}, "
                    f"expected {type_.name}"
                )
        if len(params) != self.param_dim:
            raise ValueError(
                f"controller {self.name} takes {self.param_dim} parameter(s), got {len(params)}"
            )
        for i, (x, lo, hi) in enumerate(zip(params, self.low, self.high, strict=True)):
            if not lo <= x <= hi or not np.isfinite(x):
                raise ValueError(
                    f"controller {self.name}: parameter {i} = {x} is outside [{lo}, {hi}]"
                )

    def action(self, objects: Sequence[Object], params: Sequence[float]) -> Action:
        self.check(objects, params)
        return Action(self, tuple(objects), tuple(float(x) for x in params))


@dataclass(frozen=True)
class Action:
    """A controller with its object arguments and continuous parameters."""

    controller: Controller
    objects: tuple[Object, ...]
    params: tuple[float, ...]

    def __repr__(self) -> str:
        objs = ", ".join(o.name for o in self.objects)
        params = ", ".join(f"{x:.4g}" for x in self.params)
        return f"{self.controller.name}({objs}; [{params}])"

    @staticmethod
    def from_json(
        data: object, controllers: Iterable[Controller], objects: Iterable[Object]
    ) -> Action:
        """The action that :func:`apl.evaluation.action_json` wrote as ``data``
        (``{"controller": NAME, "objects": [NAME, ...], "params": [x, ...]}``, a step of
        ``apl plan``'s actions/taskNNN.json), over a domain's ``controllers`` and a task's
        ``objects``; anything else is a ValueError naming what is wrong."""
        if not isinstance(data, Mapping):
            raise ValueError(
                f"an action is an object with controller, objects and params, got {data!r}"
            )
        missing = [k for k in ("controller", "objects", "params") if k not in data]
        if missing:
            raise ValueError(f"action {dict(data)} has no {', '.join(missing)}")
        name, names, params = data["controller"], data["objects"], data["params"]
        by_name = {c.name: c for c in controllers}
        if not isinstance(name, str) or name not in by_name:
            raise ValueError(f"action controller {name!r} is not one of {', '.join(by_name)}")
        if not isinstance(names, list) or not isinstance(params, list):
            raise ValueError(f"action {name}: objects and params must be lists")
        known = {o.name: o for o in objects}
        unknown = [n for n in names if not isinstance(n, str) or n not in known]
        if unknown:
            raise ValueError(f"action {name}: the task has no object {unknown[0]!r}")
        if not all(isinstance(x, int | float) and not isinstance(x, bool) for x in params):
            raise ValueError(f"action {name}: params must be numbers, got {params!r}")
        return by_name[name].action([known[n] for n in names], [float(x) for x in params])


@dataclass(frozen=True)
class Task:
    """An initial state and a goal: a set of ground atoms that must hold at the end."""

    init: State = field(compare=False)
    goal: frozenset[GroundAtom]

    @property
    def objects(self) -> list[Object]:
        return self.init.objects
