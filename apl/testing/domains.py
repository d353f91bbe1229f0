"""``check_domain``: the conformance check every domain should pass, built-in or a user's.

In the spirit of Gymnasium's ``check_env``: small named sub-checks sample a few tasks and
check what the :class:`~apl.domain.Domain` contract promises. A failure raises
``AssertionError("check_domain[<subcheck>]: ...")``. The sub-checks, in order:

* ``interface``: a name, a positive horizon, uniquely named types, predicates and
  controllers whose argument types are the domain's own.
* ``expert``: the expert's interpretation covers every predicate (and nothing else), and
  each classifier answers a batch of groundings with one bool per grounding.
* ``tasks``: each split's stream is reproducible under a seed, tasks use the domain's types
  and predicates, and a task survives ``task_to_json`` / ``task_from_json``.
* ``bounds``: ``simulate`` refuses, with a ValueError, an action whose parameters lie
  outside the controller's bounds or whose objects have the wrong types (the action is
  built directly, bypassing ``Controller.action``'s own check).
* ``deterministic``: the same state and action give the same next state to 1e-9, whatever
  was simulated in between, and ``simulate`` leaves its input state alone.
* ``roundtrip``: for domains with a physics world (a ``roundtrip(state)`` method, see
  :class:`WorldRoundTrip`), loading a state into the world and reading it back gives it
  back to 1e-9.
* ``demonstrations``: the scripted demonstrator's plans use valid actions and reach their
  goals according to the expert, within ``max_eval_steps``.
* ``operators``: each demonstration step that changes the expert's abstract state follows
  a reference operator: one grounding of it uses the step's controller on the step's
  objects, its preconditions hold before the step, and its effects are exactly the
  step's; and, where the controller has parameters, at least one of ``n_samples`` actions
  its sampler draws in that state reaches the effects too. A failure names the operator,
  the grounding, and the precondition or effect (with its variables) that failed.
* ``oracle``: the bilevel planner (pyperplan, the paper's settings) with the reference
  operators, their samplers and the expert solves the first ``oracle_tasks`` tasks of each
  split, as ``apl plan --oracle`` does.
* ``render``: a domain that renders returns an (H, W, 3) uint8 image.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol, TypeVar, runtime_checkable

import numpy as np

from apl.abstraction import Interpretation, abstract, goal_holds, groundings
from apl.domain import SPLITS, Domain
from apl.operators import GroundOperator, ground_operators, typed_tuples
from apl.planning.bilevel import BilevelConfig
from apl.planning.oracle import oracle_planner
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.structs import Action, GroundAtom, LiftedAtom, Object, State, Task, Type, Variable

TOLERANCE = 1e-9
T = TypeVar("T")


@runtime_checkable
class WorldRoundTrip(Protocol):
    """A domain whose states live in a physics world it can load them into and read out."""

    def roundtrip(self, state: State) -> State: ...


class _Checker:
    """Runs the sub-checks on one domain; each failure names its sub-check."""

    def __init__(self, domain: Domain, n_tasks: int, oracle_tasks: int, seed: int) -> None:
        self.domain = domain
        self.n_tasks = n_tasks
        self.oracle_tasks = oracle_tasks
        self.seed = seed
        self.check = ""
        self._tasks: list[Task] = []

    def fail(self, message: str) -> AssertionError:
        name = getattr(self.domain, "name", type(self.domain).__name__)
        return AssertionError(f"check_domain[{self.check}]: {name}: {message}")

    def require(self, ok: bool, message: str) -> None:
        if not ok:
            raise self.fail(message)

    def call(self, what: str, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)``, with any exception but an AssertionError reported as a failure."""
        try:
            return fn(*args)
        except AssertionError:
            raise
        except Exception as err:
            raise self.fail(f"{what} raised {type(err).__name__}: {err}") from err

    def tasks(self) -> list[Task]:
        """A few tasks of each split (sampled once, shared by the later sub-checks)."""
        if not self._tasks:
            for split in SPLITS:
                self._tasks.extend(
                    self.call(
                        f"sample_tasks({split!r})",
                        self.domain.sample_tasks,
                        split,
                        self.n_tasks,
                        self.seed,
                    )
                )
        return self._tasks

    def run(self) -> None:
        for name, check in (
            ("interface", self.interface),
            ("expert", self.expert),
            ("tasks", self.task_streams),
            ("bounds", self.bounds),
            ("deterministic", self.deterministic),
            ("roundtrip", self.roundtrip),
            ("demonstrations", self.demonstrations),
            ("operators", self.operators),
            ("oracle", self.oracle),
            ("render", self.render),
        ):
            self.check = name
            check()

    def interface(self) -> None:
        d = self.domain
        name, horizon = getattr(d, "name", None), getattr(d, "horizon", None)
        self.require(isinstance(name, str) and bool(name), "needs a class attribute name, a str")
        self.require(
            isinstance(horizon, int) and horizon > 0,
            f"needs a class attribute horizon, a positive int, not {horizon!r}",
        )
        types = set(d.types)
        named: dict[str, list[str]] = {
            "type": [t.name for t in d.types],
            "predicate": [p.name for p in d.predicates],
            "controller": [c.name for c in d.controllers],
        }
        for kind, names in named.items():
            self.require(len(names) == len(set(names)), f"two {kind}s share a name: {names}")
        typed: list[tuple[str, tuple[Type, ...]]] = [(p.name, p.types) for p in d.predicates]
        typed += [(c.name, c.types) for c in d.controllers]
        for name, arg_types in typed:
            stray = [t.name for t in arg_types if t not in types]
            self.require(not stray, f"{name} uses type(s) {stray} the domain lacks")

    def expert(self) -> None:
        interp = self.call("expert_interpretation()", self.domain.expert_interpretation)
        self.require(isinstance(interp, Mapping), "the interpretation is not a mapping")
        covered = {p.name for p in interp}
        wanted = {p.name for p in self.domain.predicates}
        self.require(covered == wanted, f"covers {sorted(covered)}, predicates {sorted(wanted)}")
        state = self.tasks()[0].init
        for pred in self.domain.predicates:
            combos = groundings(pred, state.objects)
            out = np.asarray(self.call(pred.name, interp[pred], state, combos))
            self.require(
                out.shape == (len(combos),) and out.dtype == bool,
                f"{pred.name} gave shape {out.shape}, dtype {out.dtype} for {len(combos)} atoms",
            )

    def task_streams(self) -> None:
        d = self.domain
        types, preds = set(d.types), set(d.predicates)
        for i, split in enumerate(SPLITS):
            mine = self.tasks()[i * self.n_tasks : (i + 1) * self.n_tasks]
            again = d.sample_tasks(split, self.n_tasks, self.seed)
            for a, b in zip(mine, again, strict=True):
                self.require(
                    a.goal == b.goal and a.init.allclose(b.init, TOLERANCE),
                    f"split {split!r}: the same seed gave a different task",
                )
        for task in self.tasks():
            stray = {o.type.name for o in task.objects if o.type not in types}
            self.require(not stray, f"a task has objects of unknown type(s) {sorted(stray)}")
            self.require(
                all(a.predicate in preds for a in task.goal),
                f"goal {sorted(task.goal)} uses unknown predicates",
            )
            self.require(
                all(o in task.init for a in task.goal for o in a.objects),
                f"goal {sorted(task.goal)} names objects the state lacks",
            )
            back = self.call("task_from_json", d.task_from_json, d.task_to_json(task))
            self.require(
                back.goal == task.goal and back.init.allclose(task.init, 0.0),
                "a task changed through task_to_json / task_from_json",
            )

    def _objects_for(self, state: State, types: tuple[Type, ...]) -> tuple[Object, ...] | None:
        return next(iter(typed_tuples(types, state.objects)), None)

    def bounds(self) -> None:
        state = self.tasks()[0].init
        for ctrl in self.domain.controllers:
            objs = self._objects_for(state, ctrl.types)
            if objs is None:
                continue
            bad: list[tuple[tuple[float, ...], str]] = [((*ctrl.low, 0.0), "a parameter too many")]
            for i in range(ctrl.param_dim):
                low, high = list(ctrl.low), list(ctrl.high)
                low[i] -= 1.0
                high[i] += 1.0
                bad += [(tuple(low), f"parameter {i} below"), (tuple(high), f"parameter {i} above")]
            for params, what in bad:
                self._refused(state, Action(ctrl, objs, params), f"{ctrl.name} with {what} bounds")
            others = [o for o in state.objects if o.type not in ctrl.types]
            if ctrl.types and others:
                wrong = (others[0], *objs[1:])
                self._refused(
                    state, Action(ctrl, wrong, ctrl.low), f"{ctrl.name} given {others[0]}"
                )

    def _refused(self, state: State, action: Action, what: str) -> None:
        try:
            self.domain.simulate(state, action)
        except ValueError:
            return
        except Exception as err:
            raise self.fail(f"{what}: raised {type(err).__name__}, not ValueError: {err}") from err
        raise self.fail(f"{what}: simulate accepted it")

    def _actions(self, task: Task, rng: np.random.Generator) -> list[Action]:
        """The first demonstration steps plus one random in-bounds action per controller."""
        actions = self.call("demonstrate", self.domain.demonstrate, task)[:3]
        for ctrl in self.domain.controllers:
            objs = self._objects_for(task.init, ctrl.types)
            if objs is not None:
                params = [float(x) for x in rng.uniform(ctrl.low, ctrl.high)]
                actions.append(ctrl.action(objs, params))
        return actions

    def deterministic(self) -> None:
        rng = np.random.default_rng(self.seed)
        tasks = self.tasks()
        for task, other in zip(tasks, tasks[1:] + tasks[:1], strict=True):
            state = task.init
            before = state.copy()
            for action in self._actions(task, rng):
                first = self.domain.simulate(state, action)
                for a in self._actions(other, rng)[:2]:
                    self.domain.simulate(other.init, a)  # put other history in between
                second = self.domain.simulate(state, action)
                self.require(first.allclose(second, TOLERANCE), f"{action} gave two next states")
                self.require(state.allclose(before, 0.0), f"simulate changed its input ({action})")
                state, before = first, first.copy()

    def roundtrip(self) -> None:
        domain = self.domain
        if not isinstance(domain, WorldRoundTrip):
            return
        rng = np.random.default_rng(self.seed)
        for task in self.tasks():
            states = [task.init]
            for action in self._actions(task, rng)[:3]:
                states.append(domain.simulate(states[-1], action))
            for state in states:
                back = self.call("roundtrip", domain.roundtrip, state)
                self.require(back.allclose(state, TOLERANCE), f"{state} came back as {back}")

    def demonstrations(self) -> None:
        d = self.domain
        interp = d.expert_interpretation()
        for task in self.tasks():
            plan = self.call("demonstrate", d.demonstrate, task)
            self.require(len(plan) <= d.max_eval_steps, f"a plan of {len(plan)} steps")
            state = task.init
            for action in plan:
                self.require(action.controller in d.controllers, f"{action} is not the domain's")
                self.call(f"{action}", action.controller.check, action.objects, action.params)
                state = d.simulate(state, action)
            self.require(
                goal_holds(state, task.goal, interp),
                f"the demonstration {plan} does not reach {sorted(task.goal)}",
            )

    def _labelled(self, task_index: int) -> str:
        """``'demo' task 2``: where the ``task_index``-th task of :meth:`tasks` comes from."""
        split, index = divmod(task_index, self.n_tasks)
        return f"{SPLITS[split]!r} task {index}"

    def operators(self) -> None:
        d = self.domain
        interp = d.expert_interpretation()
        operators = self.call("reference_operators()", d.reference_operators)
        rng = np.random.default_rng(self.seed)
        n_samples = BilevelConfig().n_samples
        for index, task in enumerate(self.tasks()):
            state = task.init
            atoms = abstract(state, d.predicates, interp)
            grounded = ground_operators(operators, state.objects)
            for step, action in enumerate(d.demonstrate(task), start=1):
                nxt = d.simulate(state, action)
                after = abstract(nxt, d.predicates, interp)
                where = f"step {step} of the demonstration of {self._labelled(index)}, {action}"
                if after != atoms:
                    op = self._explaining(grounded, action, atoms, after, where)
                    self._sampled(op, state, atoms, interp, rng, n_samples, where)
                state, atoms = nxt, after

    def _explaining(
        self,
        grounded: list[GroundOperator],
        action: Action,
        before: frozenset[GroundAtom],
        after: frozenset[GroundAtom],
        where: str,
    ) -> GroundOperator:
        """The reference grounding that explains a demonstration step; a failure names the
        nearest one and what it gets wrong."""
        same = [g for g in grounded if g.operator.controller == action.controller]
        self.require(
            bool(same), f"{where}: no reference operator uses controller {action.controller.name}"
        )
        candidates = [g for g in same if g.controller_objects() == action.objects]
        self.require(
            bool(candidates),
            f"{where}: no grounding of {', '.join(sorted({g.name for g in same}))} "
            f"drives {action.controller.name} on {', '.join(map(repr, action.objects))}",
        )
        misses = [(_mismatches(g, before, after), g) for g in candidates]
        problems, nearest = min(misses, key=lambda m: len(m[0]))
        self.require(
            not problems,
            f"{where}: follows no reference operator; the nearest, {nearest}: "
            + "; ".join(problems),
        )
        return nearest

    def _sampled(
        self,
        op: GroundOperator,
        state: State,
        before: frozenset[GroundAtom],
        interp: Interpretation,
        rng: np.random.Generator,
        n_samples: int,
        where: str,
    ) -> None:
        """At least one of ``n_samples`` actions from ``op``'s sampler reaches its effects
        in ``state``, as refinement asks of it."""
        if not op.operator.controller.param_dim:
            return  # the demonstration's own action: the objects decide it
        wanted = op.apply(before)
        lacking: list[frozenset[GroundAtom]] = []
        for _ in range(n_samples):
            action = self.call(f"the sampler of {op}", op.sample_action, state, rng)
            nxt = self.domain.simulate(state, action)
            lacking.append(wanted - abstract(nxt, self.domain.predicates, interp))
            if not lacking[-1]:
                return
        # what every sample missed, or the first sample's misses if they differ throughout
        missed = frozenset.intersection(*lacking) or lacking[0]
        raise self.fail(
            f"{where}: none of {n_samples} actions the sampler of {op.operator.name} drew for "
            f"{op} gave {_described(op, missed)}; the demonstration's action did"
        )

    def oracle(self) -> None:
        d = self.domain
        planner = oracle_planner(d, PyperplanPlanner(), BilevelConfig())
        rng = np.random.default_rng(self.seed)
        for index, task in enumerate(self.tasks()):
            if index % self.n_tasks >= self.oracle_tasks:
                continue
            result = self.call(f"planning {self._labelled(index)}", planner.plan, task, rng)
            self.require(
                result.solved,
                f"the reference operators do not solve {self._labelled(index)} "
                f"(goal {sorted(task.goal)}): {result.reason}",
            )

    def render(self) -> None:
        if type(self.domain).render is Domain.render:
            return
        image = np.asarray(self.call("render", self.domain.render, self.tasks()[0].init))
        self.require(
            image.ndim == 3 and image.shape[2] == 3 and image.dtype == np.uint8,
            f"render gave shape {image.shape} dtype {image.dtype}, not (H, W, 3) uint8",
        )


def _mismatches(
    op: GroundOperator, before: frozenset[GroundAtom], after: frozenset[GroundAtom]
) -> list[str]:
    """What keeps ``op`` from explaining the step ``before`` -> ``after``: each precondition
    false before it, each effect that did not happen, each change it does not make."""
    sub = dict(zip(op.operator.parameters, op.objects, strict=True))
    problems = [
        f"its precondition {_named(lifted, sub)} is false before the step"
        for lifted in sorted(op.operator.preconditions)
        if lifted.ground(sub) not in before
    ]
    problems += [
        f"its add effect {_named(lifted, sub)} does not hold after it"
        for lifted in sorted(op.operator.add_effects)
        if lifted.ground(sub) not in after
    ]
    problems += [
        f"its delete effect {_named(lifted, sub)} still holds after it"
        for lifted in sorted(op.operator.delete_effects)
        if lifted.ground(sub) in after and lifted.ground(sub) not in op.add_effects
    ]
    predicted = op.apply(before)
    problems += [
        f"the step also made {atom} true" for atom in sorted(after - predicted - op.delete_effects)
    ]
    problems += [
        f"the step also made {atom} false" for atom in sorted(predicted - after - op.add_effects)
    ]
    return problems


def _named(lifted: LiftedAtom, sub: Mapping[Variable, Object]) -> str:
    """``At(?robot, ?to) = At(rob, l2)``: a lifted atom with its grounding."""
    return f"{lifted} = {lifted.ground(sub)}"


def _described(op: GroundOperator, atoms: frozenset[GroundAtom]) -> str:
    """The atoms an operator's step should have left true: each add effect with its lifted
    form (``its add effect At(?robot, ?to) = At(rob, l2)``), any other as one it keeps."""
    sub = dict(zip(op.operator.parameters, op.objects, strict=True))
    lifted = {a.ground(sub): a for a in op.operator.add_effects}
    parts = [
        f"its add effect {_named(lifted[atom], sub)}"
        if atom in lifted
        else f"{atom}, which it does not delete"
        for atom in sorted(atoms)
    ]
    return ", ".join(parts)


def check_domain(domain: Domain, *, n_tasks: int = 3, oracle_tasks: int = 2, seed: int = 0) -> None:
    """Run every sub-check on ``domain``; raise AssertionError naming the first that fails.

    ``n_tasks`` tasks of each split are sampled with ``seed``; the ``oracle`` sub-check
    plans for the first ``oracle_tasks`` of each (0 skips it). See the module docstring for
    the sub-checks.
    """
    if n_tasks < 1:
        raise ValueError(f"n_tasks must be at least 1, got {n_tasks}")
    if not 0 <= oracle_tasks <= n_tasks:
        raise ValueError(f"oracle_tasks must lie in [0, n_tasks = {n_tasks}], got {oracle_tasks}")
    _Checker(domain, n_tasks, oracle_tasks, seed).run()
