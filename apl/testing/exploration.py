"""``check_explorer`` and ``check_query_policy``: the conformance checks of the two
exploration plugin kinds.

Run them in a plugin's tests on what the plugin registers (the class or function marked
with ``@plugin``), not on an instance: like apl, the checks build it themselves, from a
context over PickPlace1D::

    from apl.testing import check_explorer, check_query_policy
    check_explorer(MyExplorer)
    check_query_policy(my_policy)

The checks' world is PickPlace1D with its reference operators and a learned
interpretation of fixture ensembles behind apl's own classifier guard: per predicate,
three members that vote by nearest neighbours over bootstrap samples of the expert's
labels of a few demonstrations, so probabilities, entropies and the members'
disagreement differ from atom to atom and state to state, as a learner's do. The first
failure raises ``AssertionError("check_explorer[<name>]: ...")`` (or
``check_query_policy[...]``). The sub-checks of ``check_explorer``:

* ``builds``: ``make(context=...)`` returns an object with ``start`` and ``next_action``;
* ``actions``: over episodes of a few tasks, every action is None (the episode ends) or an
  :class:`~apl.structs.Action` of one of the context's controllers, on objects of the
  state, of the controller's types, with parameters within its bounds;
* ``no_operators``: the same with models that have no operators yet, as a run's may;
* ``deterministic``: two explorers built alike, given generators seeded alike, act alike;
* ``restart``: ``start`` begins afresh: an explorer stopped mid-episode and started on a
  new task acts as a new one would. A resumed run rebuilds its explorer from nothing, so
  anything carried from one episode to the next would make it differ from a run that
  never stopped.

And of ``check_query_policy``:

* ``builds``: ``make(context=...)`` returns a callable;
* ``subset``: in every state of a few episodes, the query is a list of distinct atoms
  from those offered, and the offered list is left as it was;
* ``empty``: offered no atoms, it asks none;
* ``stateless``: the same state, atoms and generator seed give the same query, whatever
  was asked in between (as with explorers, a resumed run rebuilds its policy).

The rules of ``actions`` and ``subset`` are :mod:`apl.explore.contracts`', which a run
enforces too: a plugin that breaks one mid-run stops it with one line naming the plugin.
Options for a plugin that takes them (a run's ``[explorer_options]`` or
``[query_policy_options]``) go to either check as ``options``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from apl.abstraction import abstract, all_ground_atoms
from apl.config import LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.explore.contracts import action_fault, query_fault
from apl.explore.explorers import (
    Explorer,
    ExplorerFactory,
    Models,
    random_action,
)
from apl.explore.query import QueryContext, QueryPolicy, QueryPolicyFactory
from apl.learner import WorldView, demonstrated_states
from apl.learning.classifier import CheckedClassifier, FloatArray
from apl.learning.dataset import AtomDataset
from apl.learning.interpretation import LearnedInterpretation
from apl.loop import explorer_context
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.structs import Action, State, Task

T = TypeVar("T")

#: the checks' settings: few trajectories and goals, and a GLIB timeout so generous that
#: the work budget (max_samples), not the machine's load, decides each plan
CONFIG = LearnConfig(max_trajs=10, glib_goals=3, glib_timeout=60.0, n_abstract=2,
                     n_samples=2, max_samples=50)  # fmt: skip
_TASKS = 3
#: actions per checked episode: more than one lookahead trajectory, so plans are refilled
_STEPS = 4
_MEMBERS = 3
_NEIGHBOURS = 3
#: demonstrations whose states, labelled by the expert, the fixture classifiers vote from
_DEMOS = 5


class _Members:
    """A fixture ensemble needing no training: each member is a nearest-neighbours vote
    over its own bootstrap sample of the training rows, so the members agree where the
    data are clear (confident atoms) and disagree near the class boundary and away from
    the data (uncertain ones), as a learned ensemble's members do."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def fit(self, X: FloatArray, y: np.ndarray) -> _Members:
        rng = np.random.default_rng(self.seed)
        self.X_, self.y_ = np.asarray(X), np.asarray(y)
        self.samples_ = [rng.integers(len(X), size=len(X)) for _ in range(_MEMBERS)]
        return self

    def member_proba(self, X: FloatArray) -> FloatArray:
        votes = []
        for sample in self.samples_:
            distance = ((np.asarray(X)[:, None, :] - self.X_[sample][None]) ** 2).sum(axis=2)
            nearest = np.argsort(distance, axis=1, kind="stable")[:, :_NEIGHBOURS]
            votes.append(self.y_[sample][nearest].mean(axis=1))
        return np.array(votes)

    def predict_proba(self, X: FloatArray) -> FloatArray:
        p = self.member_proba(X).mean(axis=0)
        return np.column_stack([1.0 - p, p])


@dataclass(frozen=True)
class _World:
    """The checks' domain, its tasks, and models with and without operators."""

    domain: PickPlace1D
    tasks: list[Task]
    models: Models
    bare: Models


@functools.cache
def _world() -> _World:
    domain = PickPlace1D()
    expert = domain.expert_interpretation()
    dataset = AtomDataset()  # every atom of the demonstrations' states, the expert's labels
    for state in demonstrated_states(domain, "demo", _DEMOS, 0):
        truth = abstract(state, domain.predicates, expert)
        for atom in all_ground_atoms(domain.predicates, state.objects):
            dataset.add(state, atom, atom in truth)
    classifiers = {
        pred: CheckedClassifier(_Members(seed=i), f"fixture-{pred.name}").fit(*dataset.xy(pred))
        for i, pred in enumerate(domain.predicates)
    }
    interpretation = LearnedInterpretation(classifiers)
    return _World(
        domain,
        domain.sample_tasks("explore", _TASKS, 0),
        Models(domain.predicates, interpretation, tuple(domain.reference_operators()), dataset),
        Models(domain.predicates, interpretation, (), dataset),
    )


class _Checker:
    """Runs named sub-checks; each failure names the check, the sub-check and the plugin."""

    def __init__(self, check: str, make: Callable[..., Any], options: Mapping[str, Any]) -> None:
        self.prefix = check
        self.make = make
        self.options = dict(options)
        self.check = "builds"

    def fail(self, message: str) -> AssertionError:
        name = getattr(self.make, "__name__", repr(self.make))
        return AssertionError(f"{self.prefix}[{self.check}]: {name}: {message}")

    def require(self, ok: bool, message: str) -> None:
        if not ok:
            raise self.fail(message)

    def call(self, what: str, fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
        """``fn(...)``, with any exception but an AssertionError reported as a failure."""
        try:
            return fn(*args, **kwargs)
        except AssertionError:
            raise
        except Exception as err:
            raise self.fail(f"{what} raised {type(err).__name__}: {err}") from err

    def build(self, context: object, methods: Sequence[str]) -> Any:
        built = self.call("make(context=...)", self.make, context=context, **self.options)
        for method in methods:
            self.require(
                callable(getattr(built, method, None)),
                f"built a {type(built).__name__}, which has no {method}()",
            )
        return built


class _ExplorerChecker(_Checker):
    def __init__(
        self, make: ExplorerFactory, config: LearnConfig, options: Mapping[str, Any]
    ) -> None:
        super().__init__("check_explorer", make, options)
        world = _world()
        self.world = world
        planner = PyperplanPlanner()
        self.context = explorer_context(config, WorldView.of(world.domain), planner)

    def new(self) -> Explorer:
        built: Explorer = self.build(self.context, ("start", "next_action"))
        return built

    def episode(
        self, explorer: Explorer, task: Task, models: Models, seed: int, steps: int = _STEPS
    ) -> list[Action | None]:
        """The actions ``explorer`` takes from ``task``'s start, each checked and simulated."""
        rng = np.random.default_rng(seed)
        state = task.init
        self.call("start", explorer.start, state, models, rng)
        actions: list[Action | None] = []
        for _ in range(steps):
            action = self.call("next_action", explorer.next_action, state, rng)
            actions.append(action)
            if action is None:
                break
            self.valid(action, state)
            state = self.call("simulate(state, action)", self.world.domain.simulate, state, action)
        return actions

    def valid(self, action: object, state: State) -> None:
        fault = action_fault(action, state, self.context.controllers)
        self.require(not fault, fault)

    def run(self) -> None:
        world = self.world
        self.new()
        self.check = "actions"
        for i, task in enumerate(world.tasks):
            self.episode(self.new(), task, world.models, seed=i)
        self.check = "no_operators"
        for i, task in enumerate(world.tasks):
            self.episode(self.new(), task, world.bare, seed=i)
        self.check = "deterministic"
        for i, task in enumerate(world.tasks):
            first = self.episode(self.new(), task, world.models, seed=10 + i)
            again = self.episode(self.new(), task, world.models, seed=10 + i)
            self.require(first == again, f"generators seeded alike, but {first} != {again}")
        self.check = "restart"
        used = self.new()
        self.episode(used, world.tasks[0], world.models, seed=20, steps=1)
        after = self.episode(used, world.tasks[1], world.models, seed=21)
        fresh = self.episode(self.new(), world.tasks[1], world.models, seed=21)
        self.require(
            after == fresh,
            f"started on a new task after an episode cut short it took {after}, where a new "
            f"explorer took {fresh}: something carried over from the last episode",
        )


def check_explorer(
    make: ExplorerFactory, config: LearnConfig = CONFIG, options: Mapping[str, Any] | None = None
) -> None:
    """Run every sub-check on the explorer ``make`` builds (a class or a function taking
    ``context=``); ``config`` is what the context carries (a small one by default), and
    ``options`` go to ``make`` beside it, as a run's ``[explorer_options]`` do."""
    _ExplorerChecker(make, config, options or {}).run()


class _QueryChecker(_Checker):
    def __init__(
        self, make: QueryPolicyFactory, config: LearnConfig, options: Mapping[str, Any]
    ) -> None:
        super().__init__("check_query_policy", make, options)
        self.context = QueryContext(config, "fixture", members=True)

    def new(self) -> QueryPolicy:
        built: QueryPolicy = self.build(self.context, ("__call__",))
        return built

    def ask(self, policy: QueryPolicy, state: State, seed: int) -> list[Any]:
        """The query of ``policy`` in ``state``, checked against the atoms offered."""
        atoms = all_ground_atoms(_world().models.predicates, state.objects)
        offered = list(atoms)
        interpretation = _world().models.interpretation
        rng = np.random.default_rng(seed)
        query = self.call("the policy", policy, state, offered, interpretation, rng)
        fault = query_fault(query, frozenset(atoms))
        self.require(not fault, fault)
        self.require(offered == atoms, "changed the list of atoms it was offered")
        return list(query)

    def states(self) -> list[State]:
        """The states of a random-action episode from each of the checks' tasks."""
        world = _world()
        rng = np.random.default_rng(0)
        found = []
        for task in world.tasks:
            state = task.init
            found.append(state)
            for _ in range(_STEPS):
                action = random_action(world.domain.controllers, state, rng)
                state = world.domain.simulate(state, action)
                found.append(state)
        return found

    def run(self) -> None:
        policy = self.new()
        states = self.states()
        self.check = "subset"
        first = [self.ask(policy, state, seed=i) for i, state in enumerate(states)]
        self.check = "empty"
        interpretation = _world().models.interpretation
        rng = np.random.default_rng(0)
        none = self.call("the policy", policy, states[0], [], interpretation, rng)
        self.require(none == [], f"offered no atoms, it returned {none!r}, not []")
        self.check = "stateless"
        again = [self.ask(policy, state, seed=i) for i, state in enumerate(states)]
        fresh = [self.ask(self.new(), state, seed=i) for i, state in enumerate(states)]
        self.require(first == again == fresh, "the same state, atoms and seed gave other queries")


def check_query_policy(
    make: QueryPolicyFactory,
    config: LearnConfig = CONFIG,
    options: Mapping[str, Any] | None = None,
) -> None:
    """Run every sub-check on the query policy ``make`` builds (a class or a function
    taking ``context=``); ``config`` is what the context carries (a small one by default),
    and ``options`` go to ``make`` beside it, as a run's ``[query_policy_options]`` do."""
    _QueryChecker(make, config, options or {}).run()
