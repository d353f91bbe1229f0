"""Each apl domain as a Gymnasium environment: ``apl.make("pickplace1d")``.

Importing this module registers ``apl/PickPlace1D-v0``, ``apl/TwoRooms-v0`` and
``apl/Blocks-v0`` with Gymnasium, so ``gymnasium.make("apl.gym:apl/Blocks-v0")`` works
without importing apl first. :func:`make` also takes any domain plugin's name.

An episode is one task of the domain's seeded ``test`` stream (``split=`` picks another):
``reset(seed=s)`` starts the stream of seed ``s`` over, so the k-th episode after it is task
k of ``apl plan --seed s``; ``reset(options={"task": task})`` plays a given
:class:`~apl.structs.Task`. ``step`` runs one controller in the domain's simulator.

Observation, a flat float64 ``Box``: one *slot* per object, the slots of each type in the
order of ``domain.types`` and each type's objects in name order; a slot is ``[present,
*features]``, all zeros where the task has fewer objects of that type than the domain has
slots (Blocks' tasks have 3 to 6 blocks, so 6 block slots). Then one 0/1 entry per ground
atom over the slots (each predicate over distinct slots of its types): 1 for the task's
goal atoms. ``env.unwrapped.observation_names`` names every entry (``block0.x``, ``goal
On(block0, block1)``); ``env.unwrapped.task`` and ``.state`` are the apl values.

Action, a ``Dict``: ``controller`` (``Discrete``, an index into ``domain.controllers``),
``objects`` (``MultiDiscrete``, slot indices of the controller's object arguments, the
first ``arity`` used; absent when no controller takes objects, as in PickPlace1D) and
``params`` (``Box`` in [-1, 1], the first ``param_dim`` mapped linearly onto the chosen
controller's bounds). An action naming an empty slot, an object of the wrong type or one
object twice does nothing; ``info["invalid_action"]`` says why. ``env.unwrapped.encode``
turns an apl :class:`~apl.structs.Action` (a plan's step) into this form.

Reward 1 and ``terminated`` when the task's goal holds according to the domain's expert,
else 0; ``truncated`` after ``domain.max_eval_steps`` steps (100, the evaluation horizon).
``render_mode="rgb_array"`` draws the state with the domain's renderer.
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from apl.abstraction import goal_holds
from apl.domain import Domain, split_rng
from apl.registry import Registry
from apl.structs import Action, GroundAtom, Object, Predicate, State, Task

__all__ = ["ENV_IDS", "SLOTS", "DomainEnv", "make"]

#: the Gymnasium id of each built-in domain
ENV_IDS = {
    "pickplace1d": "apl/PickPlace1D-v0",
    "two_rooms": "apl/TwoRooms-v0",
    "blocks": "apl/Blocks-v0",
}
#: object slots per type of the built-in domains: the most objects of a type any task has
SLOTS: dict[str, dict[str, int]] = {
    "pickplace1d": {"block": 2, "target": 2, "robot": 1},
    "two_rooms": {"block": 3, "robot": 1, "dial": 1},
    "blocks": {"block": 6, "robot": 1},
}

Observation = np.ndarray


class DomainEnv(gymnasium.Env[Observation, dict[str, Any]]):
    """One apl domain as a Gymnasium environment (the module's docstring has the spaces).

    ``domain`` is a domain plugin's name (``plugins`` are drop-in folders to find it in) or
    a :class:`~apl.domain.Domain`; ``slots`` maps each type name to its number of object
    slots (default: :data:`SLOTS`, or the counts of the split's first task for a domain
    not listed there).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}  # noqa: RUF012 (Gymnasium's)

    def __init__(
        self,
        domain: str | Domain = "pickplace1d",
        *,
        split: str = "test",
        slots: Mapping[str, int] | None = None,
        render_mode: str | None = None,
        plugins: Sequence[str | Path] = (),
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        split_rng(0, split)  # refuses an unknown split
        self.domain: Domain = (
            Registry.discover(plugins).create("domains", domain)
            if isinstance(domain, str)
            else domain
        )
        self.split = split
        self.render_mode = render_mode
        self._expert = self.domain.expert_interpretation()  # judges the goal, as evaluation does
        counts = slots or SLOTS.get(self.domain.name) or _counts(self.domain, split)
        self._slot_types = [t for t in self.domain.types for _ in range(counts.get(t.name, 0))]
        #: each slot's name (``block0``, ..., ``robot0``); ``objects`` in an action index these
        self.slot_names: tuple[str, ...] = tuple(_slot_names(self._slot_types))
        self._goal_atoms = [
            (pred, combo)
            for pred in self.domain.predicates
            for combo in itertools.permutations(range(len(self._slot_types)), pred.arity)
            if all(self._slot_types[i] == t for i, t in zip(combo, pred.types, strict=True))
        ]
        self.observation_names: tuple[str, ...] = (
            *(
                f"{name}.{feature}"
                for name, type_ in zip(self.slot_names, self._slot_types, strict=True)
                for feature in ("present", *type_.feature_names)
            ),
            *(
                f"goal {pred.name}({', '.join(self.slot_names[i] for i in combo)})"
                for pred, combo in self._goal_atoms
            ),
        )
        n_goal = len(self._goal_atoms)  # per slot: present in [0, 1], features unbounded
        low = np.concatenate([np.r_[0.0, np.full(t.dim, -np.inf)] for t in self._slot_types])
        high = np.concatenate([np.r_[1.0, np.full(t.dim, np.inf)] for t in self._slot_types])
        low, high = np.r_[low, np.zeros(n_goal)], np.r_[high, np.ones(n_goal)]
        self.observation_space = spaces.Box(low, high, dtype=np.float64)
        controllers = self.domain.controllers
        self._arity = max(len(c.types) for c in controllers)
        self._param_dim = max(c.param_dim for c in controllers)
        action: dict[str, spaces.Space[Any]] = {"controller": spaces.Discrete(len(controllers))}
        if self._arity:
            action["objects"] = spaces.MultiDiscrete([len(self._slot_types)] * self._arity)
        action["params"] = spaces.Box(-1.0, 1.0, (self._param_dim,), dtype=np.float64)
        self.action_space = spaces.Dict(action)
        self._task_rng: np.random.Generator | None = None
        #: the episode's task and state, and the task's object in each slot (None: empty)
        self.task: Task | None = None
        self.state: State | None = None
        self._slots: list[Object | None] = []
        self._steps = 0

    # -- the Gymnasium API -------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode: the next task of the stream (``seed`` starts the stream of
        that seed over), or ``options["task"]``."""
        super().reset(seed=seed)
        if seed is not None:
            self._task_rng = split_rng(seed, self.split)
        elif self._task_rng is None:  # unseeded: Gymnasium's own random seed
            self._task_rng = self.np_random
        task = (options or {}).get("task") or self.domain.sample_task(self.split, self._task_rng)
        self._slots = self._assign(task)
        self.task, self.state, self._steps = task, task.init, 0
        return self._observation(), {"goal": sorted(map(repr, task.goal))}

    def step(
        self, action: Mapping[str, Any]
    ) -> tuple[Observation, float, bool, bool, dict[str, Any]]:
        """Run the chosen controller once; reward 1 and terminated when the goal holds."""
        if self.task is None or self.state is None:
            raise RuntimeError("call reset() before step()")
        info: dict[str, Any] = {}
        decoded = self.decode(action)
        if isinstance(decoded, str):
            info["invalid_action"] = decoded
        else:
            self.state = self.domain.simulate(self.state, decoded)
            info["action"] = repr(decoded)
        self._steps += 1
        solved = goal_holds(self.state, self.task.goal, self._expert)
        truncated = not solved and self._steps >= self.domain.max_eval_steps
        return self._observation(), float(solved), solved, truncated, info

    def render(self) -> np.ndarray | None:
        """The state as an RGB image (height, width, 3) when ``render_mode="rgb_array"``."""
        if self.render_mode is None or self.state is None:
            return None
        return self.domain.render(self.state)

    def close(self) -> None:
        """Release the domain's simulator (a PyBullet client)."""
        self.domain.close()

    # -- between apl's values and the spaces -------------------------------------------

    def encode(self, action: Action) -> dict[str, Any]:
        """An apl action (a plan step) of this episode's task as an action of the space."""
        ctrl = action.controller
        out: dict[str, Any] = {"controller": self.domain.controllers.index(ctrl)}
        if self._arity:
            slots = [self._slots.index(o) for o in action.objects]
            out["objects"] = np.array(slots + [0] * (self._arity - len(slots)), dtype=np.int64)
        low, high = np.array(ctrl.low), np.array(ctrl.high)
        unit = 2 * (np.array(action.params) - low) / (high - low) - 1
        out["params"] = np.r_[unit, np.zeros(self._param_dim - len(unit))]
        return out

    def decode(self, action: Mapping[str, Any]) -> Action | str:
        """The apl action an action of the space stands for, or why it is invalid."""
        ctrl = self.domain.controllers[int(action["controller"])]
        picked = [int(i) for i in action.get("objects", ())][: len(ctrl.types)]
        objects = [self._slots[i] for i in picked]
        if len(set(picked)) < len(picked):
            return f"{ctrl.name} names one slot twice"
        for slot, obj, type_ in zip(picked, objects, ctrl.types, strict=True):
            if obj is None or obj.type != type_:
                return f"{ctrl.name} needs a {type_.name} in slot {slot}, which holds {obj}"
        low, high = np.array(ctrl.low), np.array(ctrl.high)
        unit = np.asarray(action["params"], dtype=np.float64)[: ctrl.param_dim]
        params = np.clip(low + (unit + 1) / 2 * (high - low), low, high)
        try:
            return ctrl.action([o for o in objects if o is not None], params.tolist())
        except ValueError as err:  # a parameter that is not a number
            return str(err)

    def _assign(self, task: Task) -> list[Object | None]:
        """The task's objects by slot; a task with more objects of a type than slots is
        refused."""
        slots: list[Object | None] = [None] * len(self._slot_types)
        for type_ in self.domain.types:
            free = [i for i, t in enumerate(self._slot_types) if t == type_]
            objects = task.init.objects_of(type_)
            if len(objects) > len(free):
                raise ValueError(
                    f"a {self.domain.name} task has {len(objects)} {type_.name} objects but "
                    f"the environment has {len(free)} slots for them; pass slots="
                )
            for i, obj in zip(free, objects, strict=False):
                slots[i] = obj
        return slots

    def _observation(self) -> Observation:
        assert self.task is not None and self.state is not None
        parts = [
            np.r_[1.0, self.state[obj]] if obj is not None else np.zeros(1 + type_.dim)
            for obj, type_ in zip(self._slots, self._slot_types, strict=True)
        ]
        goal = self.task.goal
        parts.append(np.array([_atom(p, c, self._slots) in goal for p, c in self._goal_atoms]))
        return np.concatenate(parts).astype(np.float64)


def _atom(pred: Predicate, combo: tuple[int, ...], slots: list[Object | None]) -> GroundAtom | None:
    """The ground atom of ``pred`` over the objects in slots ``combo``; None for an empty slot."""
    objects = [slots[i] for i in combo]
    return None if None in objects else pred(*[o for o in objects if o is not None])


def _counts(domain: Domain, split: str) -> dict[str, int]:
    """The objects per type name of the first task of ``split``'s seed-0 stream."""
    task = domain.sample_tasks(split, 1, 0)[0]
    return dict(Counter(o.type.name for o in task.objects))


def _slot_names(types: Sequence[Any]) -> list[str]:
    """``block0, block1, ..., robot0``: each slot named by its type and its index within it."""
    seen: Counter[str] = Counter()
    names = []
    for type_ in types:
        names.append(f"{type_.name}{seen[type_.name]}")
        seen[type_.name] += 1
    return names


def _env_id(domain: str) -> str:
    """The Gymnasium id of ``domain``'s environment, registered on first use."""
    env_id = ENV_IDS.get(domain, f"apl/{domain}-v0")
    if env_id not in gymnasium.registry:
        gymnasium.register(env_id, entry_point="apl.gym:DomainEnv", kwargs={"domain": domain})
    return env_id


def make(domain: str = "pickplace1d", **kwargs: Any) -> gymnasium.Env[Observation, Any]:
    """``gymnasium.make`` of ``domain``'s environment (a built-in's id, or one registered
    now for a domain plugin's name); ``kwargs`` go to :class:`DomainEnv` (``render_mode``,
    ``split``, ``slots``, ``plugins``)."""
    return gymnasium.make(_env_id(domain), **kwargs)


for _name in ENV_IDS:
    _env_id(_name)
