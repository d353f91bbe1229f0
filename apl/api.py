"""apl from Python: learn a run, load a run's models, plan with them.

``apl.learn`` runs the loop ``apl learn`` runs (it is the same code: :func:`open_run`);
``apl.load_run`` rebuilds a run's learned classifiers, operators and samplers from its
checkpoint, as ``apl plan --run`` does, and plans or evaluates with them::

    import apl

    apl.learn({"domain": "pickplace1d", "transitions": 30, "eval_every": 5}, out="runs/nb")
    run = apl.load_run("runs/nb")
    task = run.test_tasks(1)[0]
    result = run.plan(task)          # result.solved, result.actions, result.sketch
    print(run.evaluate(10).solved, run.pddl)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apl.abstraction import Interpretation, abstract
from apl.config import LearnConfig
from apl.domain import Domain
from apl.evaluation import EvaluationSummary, TaskOutcome, evaluate
from apl.learning.interpretation import LearnedAtomClassifier
from apl.loop import learned_planner, open_run, read_config
from apl.operators import Operator
from apl.planning.bilevel import BilevelConfig, BilevelPlanner, BilevelResult
from apl.planning.planner import TaskPlanner
from apl.registry import Registry
from apl.rundir import RunDir
from apl.structs import GroundAtom, State, Task

__all__ = ["LearnedRun", "learn", "load_run", "open_run"]

PathLike = str | Path


def learn(
    config: LearnConfig | Mapping[str, Any] | PathLike | None = None,
    *,
    out: PathLike,
    resume: bool = False,
    plugins: Sequence[PathLike] = (),
    trust_run: bool = False,
    on_progress: Callable[[dict[str, Any]], None] | None = None,
    **keys: Any,
) -> dict[str, Any]:
    """Run the active learning loop into the run directory ``out``, as ``apl learn`` does.

    ``config`` is a :class:`~apl.config.LearnConfig`, a mapping of its keys, or a TOML
    file of them; ``keys`` override single keys (``transitions=30``). With ``resume``,
    continue the stopped run in ``out`` as its config.json says (give no config then).
    ``plugins`` are drop-in plugin folders (``--plugins``); ``trust_run`` lets a resumed
    run's config.json name code of its own (``--trust-run``); ``on_progress`` is called with
    the run's summary after each episode. Returns the final summary (``apl learn --json``):
    run, domain, approach, episode, transitions, query_cost, solved, tasks, done.
    """
    registry = Registry.discover(plugins)
    if resume:
        if config is not None or keys:
            raise ValueError(
                f"resume continues {out} as its config.json says; give no config or keys "
                "(to change a run, start a new one)"
            )
        cfg = None
    else:
        cfg = _config(config, keys)
    with open_run(Path(out), registry, cfg, trust=trust_run) as run:
        run.explore(on_progress)
    return run.summary()


def _config(
    config: LearnConfig | Mapping[str, Any] | PathLike | None, keys: Mapping[str, Any]
) -> LearnConfig:
    """``config`` as a LearnConfig, with ``keys`` put over it."""
    if isinstance(config, str | Path):
        base = LearnConfig.read_toml(Path(config))
    elif isinstance(config, LearnConfig):
        base = config.to_json()
    else:
        base = dict(config or {})
    return LearnConfig.from_mapping({**base, **keys})


@dataclass
class LearnedRun:
    """A run's learned models, rebuilt from its checkpoint, ready to plan with.

    ``domain`` is the run's domain (its simulator, task streams and expert), ``planner``
    the bilevel planner over the learned operators, samplers and predicate classifiers.
    Close it (or use it in a ``with`` block) to release the domain's simulator.
    """

    path: Path
    config: LearnConfig
    domain: Domain
    planner: BilevelPlanner

    @property
    def operators(self) -> tuple[Operator, ...]:
        """The learned operators, each with its learned sampler."""
        return self.planner.operators

    @property
    def interpretation(self) -> Interpretation:
        """The learned classifier of each predicate (``interpretation[P](state, groundings)``)."""
        return self.planner.interpretation

    @property
    def classifiers(self) -> dict[str, Any]:
        """The fitted classifier plugin instance of each predicate, by predicate name
        (``predict_proba`` over the rows :func:`apl.learning.features.features` builds)."""
        return {
            p.name: c.classifier
            for p, c in self.planner.interpretation.items()
            if isinstance(c, LearnedAtomClassifier)
        }

    @property
    def pddl(self) -> str:
        """The learned operators as a PDDL domain (``learned/domain.pddl``)."""
        return self.planner.domain_text

    @property
    def metrics(self) -> list[dict[str, Any]]:
        """The run's ``metrics.jsonl``: one dict per evaluation."""
        return RunDir(self.path).read_metrics()

    def abstract(self, state: State) -> frozenset[GroundAtom]:
        """The ground atoms the learned classifiers say hold in ``state``."""
        return abstract(state, self.planner.predicates, self.planner.interpretation)

    def test_tasks(self, n: int | None = None, seed: int | None = None) -> list[Task]:
        """The first ``n`` held-out tasks (default: the run's ``eval_tasks``) of the
        stream of ``seed`` (default: the run's seed): the tasks the run was evaluated on."""
        return self.domain.sample_tasks(
            "test",
            self.config.eval_tasks if n is None else n,
            self.config.seed if seed is None else seed,
        )

    def plan(self, task: Task, seed: int = 0) -> BilevelResult:
        """Bilevel planning for ``task`` with the learned models; samplers draw from ``seed``."""
        return self.planner.plan(task, np.random.default_rng(seed))

    def evaluate(
        self,
        n_tasks: int | None = None,
        seed: int | None = None,
        on_task: Callable[[TaskOutcome], None] | None = None,
    ) -> EvaluationSummary:
        """Plan for the first ``n_tasks`` held-out tasks, execute each plan and let the
        expert judge it, as ``apl plan --run RUN --tasks N --seed S`` does."""
        seed = self.config.seed if seed is None else seed
        tasks = self.test_tasks(n_tasks, seed)
        expert = self.domain.expert_interpretation()
        return evaluate(
            self.planner, tasks, simulate=self.domain.simulate, expert=expert, seed=seed,
            max_steps=self.domain.max_eval_steps, on_task=on_task,
        )  # fmt: skip

    def close(self) -> None:
        """Release the domain's simulator (a PyBullet client)."""
        self.domain.close()

    def __enter__(self) -> LearnedRun:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()


def load_run(
    path: PathLike,
    *,
    planner: str | TaskPlanner = "portfolio",
    bilevel: BilevelConfig | None = None,
    domain_file: PathLike | None = None,
    plugins: Sequence[PathLike] = (),
    trust_run: bool = False,
) -> LearnedRun:
    """A run's learned models, rebuilt deterministically from its checkpoint (nothing is
    unpickled), as ``apl plan --run`` rebuilds them; the same defaults: the ``portfolio``
    planner and :class:`~apl.planning.bilevel.BilevelConfig`'s settings.

    ``planner`` is a planner plugin's name or a :class:`~apl.planning.planner.TaskPlanner`
    (e.g. a configured ``command`` planner); with ``domain_file``, the operators come from
    that (edited) PDDL file, as with ``apl plan --domain-file``; ``plugins`` are the
    drop-in folders the run's plugins came from; ``trust_run`` lets the run's config.json
    name code of its own (its recorded plugin folders, a classifier module outside
    scikit-learn), as ``--trust-run`` does.
    """
    run_dir = Path(path)
    registry = Registry.discover(plugins)
    task_planner = registry.create("planners", planner) if isinstance(planner, str) else planner
    domain, bilevel_planner = learned_planner(
        run_dir,
        registry,
        task_planner,
        bilevel or BilevelConfig(),
        None if domain_file is None else Path(domain_file),
        trust=trust_run,
    )
    return LearnedRun(run_dir, read_config(run_dir), domain, bilevel_planner)
