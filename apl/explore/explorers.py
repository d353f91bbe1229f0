"""Explorers: which action to take next during an exploration episode.

* ``lookahead`` (the paper's Algorithm 1): sample ``max_trajs`` trajectories of up to
  ``max_horizon`` steps by drawing an applicable learned operator and its sampler's action
  at each step, simulate them, score each visited state by the summed entropy of all its
  ground atoms, and execute the best trajectory. A trajectory stops early when no operator
  applies; when no trajectory has a step, a random action is taken. A sampled action that
  leaves the state unchanged is drawn again, up to ``max_resamples`` times, and the
  trajectory ends when none changes anything. Defaults from the authors' code: 100
  trajectories of length 2, 10 resamples. The paper sums entropy over every ground
  atom (Algorithm 1); the authors' code only over atoms classified true; apl follows the
  paper unless the config's ``lookahead_atoms`` is "true". With ``repeated_objects`` the
  atoms scored include groundings with a repeated object, as the authors' code grounds.
* ``glib`` (GLIB-L1): babble ``n_goals`` goals of one ground atom that does not hold now,
  most novel first (fewest positive labels of its predicate), plan to each with the learned
  models and execute the first plan found; a random action when none is found.
* ``hybrid`` (the future work the paper's results name): GLIB's plan to a babbled goal, then
  lookahead from the state that plan reached, then a new goal, and so on; lookahead at
  once when no goal plan is found, a random action when neither finds one.
* ``random``: a uniformly random action (controller, objects, parameters).
* ``none``: no action; the episode ends after the initial state's query.

With the config's ``episode_end = "plan"`` the planning explorers (``lookahead``, ``glib``,
``hybrid``) end the episode once their first plan is used up, as the authors' lookahead
episodes do; the random action taken when no plan is found counts as a plan of one action.
``random`` and ``none`` have no plans, and the loop's horizon ends their episodes.

Explorers are plugins (group ``explorers``): each name above is registered as a factory
here, called with the keyword argument ``context`` (an :class:`ExplorerContext`) and the
config's ``explorer_options`` table as further keywords, as a drop-in explorer is
(docs/plugins.md). The factories read their settings from the run's config, and take as
options their class's constructor parameters (``lookahead``: ``max_trajs``,
``max_horizon``, ``max_resamples``; ``glib``: ``n_goals``; ``hybrid``: all four), an
option winning over the config key of its setting (``max_trajs``, ``max_horizon``,
``glib_goals``); the classes keep plain constructors for tests and for other explorers to
reuse.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from apl.abstraction import abstract, all_ground_atoms
from apl.config import LearnConfig
from apl.learning.classifier import FloatArray
from apl.learning.interpretation import binary_entropy
from apl.learning.models import Models
from apl.operators import GroundOperator, ground_operators, typed_tuples
from apl.planning.bilevel import BilevelPlanner, Simulator
from apl.structs import Action, Controller, GroundAtom, State, Task

#: lookahead's draws of an action that changes the state before its trajectory ends (the
#: authors' code's)
MAX_RESAMPLES = 10


@runtime_checkable
class Explorer(Protocol):
    """Chooses actions within an episode; ``start`` is called at each episode's reset.

    ``next_action`` returning None ends the episode. Every random draw comes from the
    ``rng`` passed in, so a run is reproducible from its seed.
    """

    def start(self, state: State, models: Models, rng: np.random.Generator) -> None: ...

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None: ...


@dataclass(frozen=True)
class ExplorerContext:
    """What an explorer plugin is built from, and all it may use besides the models it is
    started with: the expert is not here, so an explorer cannot peek at the true
    predicates.

    ``config`` carries the settings (``max_trajs``, ``max_horizon``, ``glib_goals``, ...);
    ``make_planner(models)`` is a bilevel planner over those models with the run's task
    planner, ``glib_max_samples`` refinement samples and at most ``glib_timeout`` seconds
    per plan, for explorers that plan to goals of their own. ``deterministic`` says that
    ``simulate`` is a function of its arguments, so an explorer may reuse a result.
    """

    config: LearnConfig
    controllers: tuple[Controller, ...]
    simulate: Simulator
    make_planner: Callable[[Models], BilevelPlanner]
    deterministic: bool = False


class ExplorerFactory(Protocol):
    """A registered explorer: a class or function called with the run's context (and the
    options of the config's ``explorer_options`` table, for one that takes any)."""

    def __call__(self, *, context: ExplorerContext) -> Explorer: ...


def random_action(
    controllers: Sequence[Controller], state: State, rng: np.random.Generator
) -> Action:
    """A controller, objects of its types and parameters, all drawn uniformly."""
    usable = [c for c in controllers if any(True for _ in typed_tuples(c.types, state.objects))]
    ctrl = usable[int(rng.integers(len(usable)))]
    combos = list(typed_tuples(ctrl.types, state.objects))
    objs = combos[int(rng.integers(len(combos)))]
    return ctrl.action(objs, rng.uniform(ctrl.low, ctrl.high).tolist())


class NoActions:
    def start(self, state: State, models: Models, rng: np.random.Generator) -> None:
        return None

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None:
        return None


class RandomActions:
    def __init__(self, controllers: Sequence[Controller]) -> None:
        self.controllers = tuple(controllers)

    def start(self, state: State, models: Models, rng: np.random.Generator) -> None:
        return None

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None:
        return random_action(self.controllers, state, rng)


class _PlanFollower:
    """Shared by the planning explorers: execute a queue of actions, refill when empty;
    with ``one_plan``, end the episode (None) instead of planning a second time."""

    def __init__(self, controllers: Sequence[Controller], one_plan: bool = False) -> None:
        self.controllers = tuple(controllers)
        self.one_plan = one_plan
        self.queue: list[Action] = []
        self.models: Models | None = None
        self.planned = False  # whether this episode has planned yet

    def start(self, state: State, models: Models, rng: np.random.Generator) -> None:
        self.models = models
        self.queue = []
        self.planned = False

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None:
        if not self.queue:
            if self.one_plan and self.planned:
                return None
            assert self.models is not None, "start() must be called before next_action()"
            self.queue = self.plan(state, self.models, rng)
            self.planned = True
        if not self.queue:
            return random_action(self.controllers, state, rng)
        return self.queue.pop(0)

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        raise NotImplementedError


class Lookahead(_PlanFollower):
    """Algorithm 1: sampled trajectories scored by the entropy of the states they visit.

    With ``memoize`` (for a deterministic simulator), a step that one of the same plan's
    trajectories already took, the same action from the same state, reuses that step's
    next state and probabilities instead of simulating and classifying again. The sampled
    trajectories, and so the plan, are the same either way. In Blocks most actions have
    no continuous parameters (Pick, Stack), so 73-83% of a late run's lookahead steps
    repeat one; in Two Rooms 25-55%; in PickPlace1D almost none
    (docs/notes/2026-12-17-performance-s10-lookahead-memo.md).

    A visited state's score sums the entropy of every ground atom, or with ``true_only``
    of those classified true; ``repeated_objects`` adds the groundings with a repeated
    object to the atoms scored (both the authors' code's choices).
    """

    def __init__(
        self,
        controllers: Sequence[Controller],
        simulate: Simulator,
        max_trajs: int = 100,
        max_horizon: int = 2,
        max_resamples: int = MAX_RESAMPLES,
        memoize: bool = False,
        *,
        one_plan: bool = False,
        true_only: bool = False,
        repeated_objects: bool = False,
    ) -> None:
        super().__init__(controllers, one_plan)
        self.simulate = simulate
        self.max_trajs = _count("max_trajs", max_trajs)
        self.max_horizon = _count("max_horizon", max_horizon)
        self.max_resamples = _count("max_resamples", max_resamples)
        self.memoize = memoize
        self.true_only = true_only
        self.repeated_objects = repeated_objects
        self._steps: dict[tuple[object, ...], _Step] = {}

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        ground = ground_operators(models.operators, state.objects)
        atoms = all_ground_atoms(models.predicates, state.objects, self.repeated_objects)
        start = abstract(state, models.predicates, models.interpretation)
        best: list[Action] = []
        best_score = -np.inf
        self._steps = {}  # one plan's steps: the models change between plans
        for _ in range(self.max_trajs):
            actions, score = self._trajectory(state, start, ground, atoms, models, rng)
            if actions and score > best_score:
                best, best_score = actions, score
        self._steps = {}
        return best

    def _step(self, state: State, action: Action) -> _Step:
        """The simulated step, reused when memoizing and this plan took it already."""
        if not self.memoize:
            return _Step(self.simulate(state, action))
        key = (
            tuple((obj, state[obj].tobytes()) for obj in state),
            action.controller.name,
            action.objects,
            action.params,
        )
        step = self._steps.get(key)
        if step is None:
            step = self._steps[key] = _Step(self.simulate(state, action))
        return step

    def _trajectory(
        self,
        state: State,
        current: frozenset[GroundAtom],
        ground: Sequence[GroundOperator],
        atoms: Sequence[GroundAtom],
        models: Models,
        rng: np.random.Generator,
    ) -> tuple[list[Action], float]:
        """One sampled trajectory from ``state`` (abstracted as ``current``) and its score.

        Each visited state is classified once: its probabilities give both its entropy
        (the score) and its abstraction (where the next step's operators apply).
        """
        actions: list[Action] = []
        score = 0.0
        for _ in range(self.max_horizon):
            applicable = [op for op in ground if op.applicable(current)]
            if not applicable:
                break
            op = applicable[int(rng.integers(len(applicable)))]
            for _ in range(self.max_resamples):  # an action that changes nothing teaches nothing
                action = op.sample_action(state, rng)
                step = self._step(state, action)
                if not step.state.allclose(state):
                    break
            else:
                break
            state = step.state
            actions.append(action)
            if step.proba is None:
                step.proba = models.interpretation.proba(state, atoms)
            proba = step.proba
            score += self._score(proba)
            current = frozenset(a for a, p in zip(atoms, proba, strict=True) if p > 0.5)
        return actions, score

    def _score(self, proba: FloatArray) -> float:
        """A visited state's score: the summed entropy of its atoms, all of them or, with
        ``true_only``, those whose probability exceeds 0.5."""
        entropy = binary_entropy(proba)
        return float((entropy[proba > 0.5] if self.true_only else entropy).sum())


@dataclass
class _Step:
    """A simulated lookahead step: the next state and, once scored, its probabilities."""

    state: State
    proba: FloatArray | None = None


class Glib(_PlanFollower):
    """GLIB-L1: plan to babbled single-atom goals, most novel first."""

    def __init__(
        self,
        controllers: Sequence[Controller],
        make_planner: Callable[[Models], BilevelPlanner],
        n_goals: int = 10,
        one_plan: bool = False,
    ) -> None:
        super().__init__(controllers, one_plan)
        self.make_planner = make_planner
        self.n_goals = n_goals

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        if not models.operators:
            return []
        current = abstract(state, models.predicates, models.interpretation)
        candidates = [
            a for a in all_ground_atoms(models.predicates, state.objects) if a not in current
        ]
        if not candidates:
            return []
        picks = rng.choice(len(candidates), size=min(self.n_goals, len(candidates)), replace=False)
        positives = {p: 0 for p in models.predicates}
        for example in models.dataset:
            positives[example.atom.predicate] += int(example.label)
        goals = sorted((candidates[int(i)] for i in picks), key=lambda a: positives[a.predicate])
        planner = self.make_planner(models)
        for goal in goals:
            result = planner.plan(Task(state, frozenset({goal})), rng, name="babbled")
            if result.solved and result.actions:
                return result.actions
        return []


class Hybrid(_PlanFollower):
    """GLIB to get somewhere new, lookahead to find what is uncertain once there.

    The paper suspects the two explorers are good at different things: GLIB plans to goals
    that are many actions away (Two Rooms, where the informative states are rooms apart),
    which lookahead's short random futures rarely reach; but a goal is a discrete atom, so
    GLIB cannot seek the low-level states that teach the most (a block partly over a
    target), which is what lookahead's entropy scoring does. So each time a plan is needed,
    this explorer alternates: first it plans, as ``glib`` does (same babbled goals, novelty
    order and planner), to a goal that does not hold now; once that plan's actions are used
    up, it samples lookahead trajectories from the state the plan actually reached and
    executes the one of highest entropy; then a new goal. Lookahead plans from the state
    reached, not from the end the plan predicts, because the learned models that made the
    plan may be wrong about where it leads. When no goal plan is found, lookahead plans at
    once from the current state rather than a random action being spent; when neither has a
    plan, the action is random (``_PlanFollower``).

    The two explorers are used for their ``plan`` alone, which depends only on the state,
    models and generator it is given, so their queues stay unused and this explorer's
    only memory is which of them planned last, reset by ``start``.
    """

    def __init__(
        self,
        controllers: Sequence[Controller],
        glib: Glib,
        lookahead: Lookahead,
        one_plan: bool = False,
    ) -> None:
        super().__init__(controllers, one_plan)
        self.glib = glib
        self.lookahead = lookahead
        self.followed_goal = False  # whether the plan just used up was GLIB's

    def start(self, state: State, models: Models, rng: np.random.Generator) -> None:
        super().start(state, models, rng)
        self.followed_goal = False

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        if not self.followed_goal:
            actions = self.glib.plan(state, models, rng)
            if actions:
                self.followed_goal = True
                return actions
        self.followed_goal = False
        return self.lookahead.plan(state, models, rng)


def _count(name: str, value: object) -> int:
    """``value``, a setting that counts something (trajectories, steps, goals): an
    integer >= 1, or a ValueError naming ``name``."""
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return value


def _one_plan(config: LearnConfig) -> bool:
    """Whether an episode ends with its explorer's first plan (``episode_end``)."""
    return config.episode_end == "plan"


def lookahead(
    *,
    context: ExplorerContext,
    max_trajs: int | None = None,
    max_horizon: int | None = None,
    max_resamples: int = MAX_RESAMPLES,
) -> Lookahead:
    """The paper's explorer, with the config's ``episode_end``, ``lookahead_atoms`` and
    ``repeated_objects``, and ``max_trajs`` and ``max_horizon`` as options give them or
    else as the config does; ``max_resamples`` is :data:`MAX_RESAMPLES` unless given."""
    config = context.config
    return Lookahead(
        context.controllers,
        context.simulate,
        config.max_trajs if max_trajs is None else max_trajs,
        config.max_horizon if max_horizon is None else max_horizon,
        max_resamples,
        memoize=context.deterministic,
        one_plan=_one_plan(config),
        true_only=config.lookahead_atoms == "true",
        repeated_objects=config.repeated_objects,
    )


def glib(*, context: ExplorerContext, n_goals: int | None = None) -> Glib:
    """GLIB-L1 with the config's ``episode_end`` and ``n_goals`` goals (by default the
    config's ``glib_goals``), planning with the context's planner."""
    config = context.config
    goals = config.glib_goals if n_goals is None else _count("n_goals", n_goals)
    return Glib(context.controllers, context.make_planner, goals, _one_plan(config))


def hybrid(
    *,
    context: ExplorerContext,
    n_goals: int | None = None,
    max_trajs: int | None = None,
    max_horizon: int | None = None,
    max_resamples: int = MAX_RESAMPLES,
) -> Hybrid:
    """GLIB's goal plans, then lookahead from where they lead, each built as its factory
    builds it, so ``glib_goals``, ``glib_max_samples``, ``glib_timeout``, ``max_trajs`` and
    ``max_horizon``, and the options, mean here what they mean there."""
    return Hybrid(
        context.controllers,
        glib(context=context, n_goals=n_goals),
        lookahead(
            context=context,
            max_trajs=max_trajs,
            max_horizon=max_horizon,
            max_resamples=max_resamples,
        ),
        _one_plan(context.config),
    )


def random_actions(*, context: ExplorerContext) -> RandomActions:
    return RandomActions(context.controllers)


def no_actions(*, context: ExplorerContext) -> NoActions:
    return NoActions()
