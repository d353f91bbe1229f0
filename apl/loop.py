"""The active learning loop of the paper's section 2, and the run directory it writes.

Initialisation: scripted demonstrations on the demo tasks, plus one positive and one
negative labelled atom per predicate; train. Then episodes until the transition budget is
spent: reset to the next exploration task (with ``explore_tasks``, to one of a fixed pool),
and for up to h steps query the expert about the current state (the query policy picks the
atoms) and take an action (the explorer picks it; with ``episode_end = "plan"`` the episode
ends when the explorer's first plan does); retrain after every episode, or every
``retrain_every`` episodes and after the last (with ``effect_checks``, beyond the paper,
then ask about the learned operators' effects and retrain again if anything was asked);
evaluate on the held-out tasks every ``eval_every`` episodes. Evaluation also runs once
before exploration, at 0 transitions.

The run directory::

    config.json        the LearnConfig
    build.json         the apl commit that started it, and each resume's (apl.provenance)
    metrics.jsonl      one line per evaluation
    checkpoint.json    data, counters and generator states after the last episode that
                       retrained (every episode, unless ``retrain_every`` is above 1)
    learned/domain.pddl, learned/problems/*.pddl   the current learned operators and tasks

Everything is written atomically, and ``resume`` continues from the checkpoint exactly as
the run would have gone on: two runs with equal configs write equal ``metrics.jsonl``
files, but for the ``eval_s`` and ``elapsed_s`` fields (seconds).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import inspect
import json
import logging
import math
import os
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from apl import checkpoint as ckpt
from apl import provenance, runfiles
from apl.abstraction import all_ground_atoms
from apl.background import BackgroundError, BackgroundMap
from apl.config import LEGACY_DOMAIN_OPTIONS, ConfigError, LearnConfig
from apl.domain import Domain, split_rng
from apl.evaluation import TaskOutcome, judge, judge_limit_s, summarize
from apl.expert import Expert, OracleExpert, initial_examples
from apl.explore.contracts import action_fault, plugin_call, query_fault
from apl.explore.effects import effect_queries
from apl.explore.explorers import Explorer, ExplorerContext
from apl.explore.query import QueryContext, QueryPolicy
from apl.human import HumanExpert, Position
from apl.io import atomic_write_json, atomic_write_text, remove_temporaries
from apl.learner import Learner, WorldView, demonstrations, planner_for
from apl.learning.classifier import classifier_factory
from apl.learning.dataset import Transition
from apl.learning.models import Models
from apl.operators import Operator
from apl.owned import open_no_follow
from apl.pddl.reader import read_domain, read_domain_file
from apl.pictures import picture
from apl.planning.bilevel import BilevelConfig, BilevelPlanner
from apl.planning.planner import TaskPlanner
from apl.registry import KINDS, PluginError, Registry
from apl.rundir import RunDir
from apl.runlock import own
from apl.snapshots import save_snapshot
from apl.structs import GroundAtom, State, Task

log = logging.getLogger(__name__)


class RunError(ValueError):
    """A run directory that cannot be used as asked; the message says how to fix it."""


@dataclass
class Parts:
    """The plugins and policies a run is assembled from."""

    domain: Domain
    learner: Learner
    expert: Expert
    query_policy: QueryPolicy
    explorer: Explorer
    task_planner: TaskPlanner
    bilevel: BilevelConfig
    #: the folders of the drop-in plugins among them, absolute (RUN/plugins.json)
    plugin_folders: list[str]


ProgressHook = Callable[[dict[str, Any]], None]


def build(config: LearnConfig, registry: Registry, run_dir: Path) -> Parts:
    """Assemble a run's parts; every plugin is loaded here, before any work starts, and
    first what they do not take is refused (:func:`check_plugin_options`)."""
    check_plugin_options(config, registry)
    domain_options = dict(config.domain_options)
    if config.transition_noise > 0:
        domain_options.update(transition_noise=config.transition_noise, noise_seed=config.seed)
    domain: Domain = registry.create("domains", config.domain, **domain_options)
    task_planner: TaskPlanner = registry.create(
        "planners", config.planner, **config.planner_options
    )
    factory = classifier_factory(
        registry, config.classifier, fit_timeout=config.fit_timeout, **config.classifier_options
    )
    world = WorldView.of(domain)
    learner = Learner(
        world,
        factory,
        seed=config.seed,
        min_operator_data=config.min_operator_data,
        min_operator_share=config.min_operator_share,
        sampler_iterations=config.sampler_iterations,
        sampler_restarts=config.sampler_restarts,
        sampler_warm_iterations=config.sampler_warm_iterations,
    )
    expert: Expert
    if config.expert == "human":
        expert = HumanExpert(
            run_dir,
            render=domain.render,
            meanings=domain.predicate_meanings,
            picture=functools.partial(picture, domain),
        )
    else:
        expert = OracleExpert(domain.expert_interpretation(), config.label_noise, config.seed)
    bilevel = BilevelConfig(config.n_abstract, config.n_samples, config.timeout, config.max_samples)
    members = callable(getattr(factory(0).plugin, "member_proba", None))
    query_context = QueryContext(config, config.classifier, members)
    return Parts(
        domain,
        learner,
        expert,
        _create(
            registry,
            "query_policies",
            config.query_policy_name,
            query_context,
            config.query_policy_options,
        ),
        _create(
            registry,
            "explorers",
            config.explorer_name,
            explorer_context(config, world, task_planner),
            config.explorer_options,
        ),
        task_planner,
        bilevel,
        sorted(
            {
                str(Path(source.removeprefix("file ")).resolve().parent)
                for group, name in _plugins_named(config)
                if (source := registry.sources.get(group, {}).get(name, "")).startswith("file ")
            }
        ),
    )


def check_plugin_options(config: LearnConfig, registry: Registry) -> None:
    """Refuse, in one line and before anything is built, what the plugins a run names do
    not take: a key of the ``explorer_options`` or ``query_policy_options`` table that its
    plugin's factory does not name (naming the plugin, the key and the keys it takes), and
    transition noise for a domain whose constructor takes no ``transition_noise``.

    Transition noise is refused there rather than left out: a run given it is named for it
    (its results cell, its report line), so a domain that silently ran without it would
    pass for a noisy run. A domain that takes it is given ``transition_noise`` and
    ``noise_seed`` (the run's seed), as PickPlace1D, the only built-in with it, is.
    :func:`build` calls this first; a sweep calls it for every cell before any runs."""
    if config.transition_noise > 0:
        names = _keywords(registry.load("domains", config.domain))
        if names is not None and "transition_noise" not in names:
            raise ConfigError(
                f"domain {config.domain!r} has no transition noise (its constructor takes no "
                "transition_noise); transition_noise (--transition-noise) is for a domain "
                "that takes it, such as pickplace1d"
            )
    for group, name, options in (
        ("explorers", config.explorer_name, config.explorer_options),
        ("query_policies", config.query_policy_name, config.query_policy_options),
    ):
        factory = registry.load(group, name)
        accepted = _keywords(factory)
        if accepted is None:  # it takes **options: it refuses what it does not use itself
            continue
        accepted.discard("context")  # apl's own argument, never an option
        for key in sorted(options):
            if key not in accepted:
                close = difflib.get_close_matches(key, sorted(accepted), n=1)
                hint = f"did you mean {close[0]!r}? " if close else ""
                takes = f"it takes {', '.join(sorted(accepted))}" if accepted else "it takes none"
                raise ConfigError(
                    f"{KINDS[group]} plugin {name!r} takes no option {key!r} ({hint}{takes})"
                )


def _keywords(factory: Callable[..., Any]) -> set[str] | None:
    """The keyword arguments a plugin's class or factory names; None when it takes any
    (``**options``) or its signature cannot be read."""
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # some builtins and C types have no signature
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return {p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)}


def explorer_context(
    config: LearnConfig, world: WorldView, task_planner: TaskPlanner
) -> ExplorerContext:
    """What a run's explorer is built from; its planner plans over the models it is
    given with the run's planning settings, but a plan's own budget: ``glib_max_samples``
    refinement samples, and ``glib_timeout`` seconds as the safety net. A budget in samples
    decides a goal plan whatever the machine's load, where the clock alone did not."""
    bilevel = BilevelConfig(
        config.n_abstract, config.n_samples, config.glib_timeout, config.glib_max_samples
    )

    def make_planner(models: Models) -> BilevelPlanner:
        return planner_for(world, models, task_planner, bilevel)

    return ExplorerContext(
        config, world.controllers, world.simulate, make_planner, world.deterministic
    )


#: the methods apl calls on an explorer and a query policy (the Protocols' members)
_METHODS = {"explorers": ("start", "next_action"), "query_policies": ("__call__",)}


def _create(
    registry: Registry, group: str, name: str, context: object, options: Mapping[str, Any]
) -> Any:
    """The explorer or query policy ``name`` built from ``context`` and its ``options``
    (the config's table for it); a value it refuses (a ``ValueError``) is an error naming
    the plugin, and one built without the methods apl will call is refused now, naming
    the plugin, rather than mid-episode."""
    try:
        built = registry.create(group, name, context=context, **options)
    except ValueError as err:
        raise PluginError(f"{KINDS[group]} plugin {name!r}: {err}") from None
    missing = [f"{m}()" for m in _METHODS[group] if not callable(getattr(built, m, None))]
    if missing:
        raise PluginError(
            f"{KINDS[group]} plugin {name!r} built a {type(built).__name__}, which has no "
            f"{' or '.join(missing)}; see docs/plugins.md"
        )
    return built


def _plugins_named(config: LearnConfig) -> list[tuple[str, str]]:
    """(group, name) of each plugin a run's config names."""
    return [("domains", config.domain), ("planners", config.planner),
            ("classifiers", config.classifier), ("explorers", config.explorer_name),
            ("query_policies", config.query_policy_name)]  # fmt: skip


def _recorded_folders(run_dir: Path) -> list[Path]:
    """The drop-in plugin folders ``RUN/plugins.json`` records (none without the file)."""
    path = RunDir(run_dir).plugins
    if not path.exists():
        return []
    folders = runfiles.read_object(path, "plugin folders").get("folders")
    if not isinstance(folders, list) or not all(isinstance(f, str) for f in folders):
        raise RunError(f"{path}: 'folders' must be a list of folder paths")
    return [Path(f) for f in folders]


def _untrusted_code(
    config: LearnConfig, registry: Registry, run_dir: Path, resumes: bool
) -> list[str]:
    """What code a config read from ``run_dir`` would have apl run that the user's own
    command has not named: plugins found in none of the folders given now (they would come
    from the folders ``RUN/plugins.json`` records), a classifier module outside
    scikit-learn, and, for a run that ``resumes``, a ``command`` planner's command line."""
    untrusted = [
        f"{KINDS[g]} {n!r} from the plugin folders RUN/plugins.json records"
        for g, n in _plugins_named(config)
        if not registry.has(g, n)
    ]
    module = registry.module_named("classifiers", config.classifier)
    if module is not None and module.partition(".")[0] != "sklearn":
        untrusted.append(f"module {module!r} (classifier {config.classifier!r})")
    if resumes and config.planner == "command":
        untrusted.append(f"the planner command {config.planner_options.get('command')!r}")
    return untrusted


def _trust_recorded_code(
    config: LearnConfig, registry: Registry, run_dir: Path, *, trust: bool, resumes: bool
) -> None:
    """Refuse, before anything is imported, a config read from a run folder that names code
    the user has not named; with ``trust``, load the plugin folders the run recorded where
    a plugin it names is not found in the folders given now (which win: they may hold a
    fixed one). A run folder from a colleague or a download is data: nothing in it runs
    unless the user says so."""
    untrusted = _untrusted_code(config, registry, run_dir, resumes)
    if not untrusted:
        return
    config_path = RunDir(run_dir).config
    if not trust:
        folders = _recorded_folders(run_dir)
        where = f" (or --plugins {folders[0]})" if folders else ""
        raise RunError(
            f"{config_path} names code a run folder does not run unless you say so: "
            f"{'; '.join(untrusted)}; if you trust {run_dir}, pass --trust-run{where}"
        )
    for folder in _recorded_folders(run_dir):
        if not folder.is_dir():
            raise RunError(
                f"{RunDir(run_dir).plugins}: plugin folder {folder}, where this run's plugins "
                "came from, is gone; restore it, or name the folder that holds them now with "
                "--plugins"
            )
        if folder.resolve() not in registry.folders:
            registry.load_dir(folder)


class Run:
    """One learning run in one directory."""

    def __init__(self, config: LearnConfig, run_dir: Path, parts: Parts) -> None:
        self.config = config
        self.files = RunDir(run_dir)
        self.parts = parts
        self.progress = ckpt.Progress()
        self.last_eval: dict[str, Any] = {}
        #: called before the run first changes a file of its folder (open_run: the log
        #: starts to be written then, so a refused start or resume writes no line)
        self.before_writing: Callable[[], None] = lambda: None
        #: the evaluation in flight: its job, its metrics line's header and its line number
        self._pending: tuple[BackgroundMap[TaskOutcome], dict[str, Any], int] | None = None
        #: a checkpoint's text waiting for the pending evaluation's metrics line
        self._deferred: str | None = None
        #: when ``progress.elapsed_s`` was last brought up to date
        self._since = time.perf_counter()
        self.rng = np.random.default_rng([config.seed, 1])
        self.explore_rng = split_rng(config.seed, "explore")
        self.test_tasks = parts.domain.sample_tasks("test", config.eval_tasks, config.seed)
        self.max_episodes = (
            config.max_episodes
            if config.max_episodes is not None
            else math.ceil(config.transitions / episode_length(config, parts.domain))
        )
        if config.approach == "no-explore":
            self.max_episodes = 0
        if isinstance(parts.expert, HumanExpert):  # the counter a person sees with a query
            parts.expert.position = self._position

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def dir(self) -> Path:
        """The run folder (``self.files`` names what is in it)."""
        return self.files.path

    def start(self) -> None:
        """Initialise from demonstrations and the expert's first examples, then evaluate."""
        if self.files.checkpoint.exists():
            raise RunError(f"{self.dir} already holds a run; resume it with --resume {self.dir}")
        self.before_writing()
        # left by an attempt killed before its first checkpoint
        remove_temporaries(*self.files.temporary_folders())
        self.files.metrics.unlink(missing_ok=True)  # and so may a metrics line
        atomic_write_json(self.files.config, self.config.to_json())
        provenance.record_start(self.files.build)
        if self.parts.plugin_folders:
            atomic_write_json(self.files.plugins, {"folders": self.parts.plugin_folders})
        learner = self.parts.learner
        domain = self.parts.domain
        learner.transitions.extend(demonstrations(domain, self.config.demos, self.config.seed))
        # every state of every demonstration, final (goal-reaching) states included
        demo_states = list(
            {id(s): s for t in learner.transitions for s in (t.state, t.next_state)}.values()
        )
        examples = initial_examples(
            domain.expert_interpretation(), domain.predicates, demo_states, self.rng
        )
        for state, atom, label in examples:
            learner.dataset.add(state, atom, label)
        learner.retrain()
        self._write_learned()
        self._evaluate()
        try:
            self._checkpoint()
            self._settle()
        except BaseException:
            self._abandon()
            raise

    def load(self) -> None:
        """Load the checkpoint and rebuild the models it implies; writes nothing."""
        path = self.files.checkpoint
        if not path.exists():
            raise RunError(f"{self.dir} has no checkpoint.json; start the run without --resume")
        data = ckpt.load(path, self.parts.domain)
        check_config_digest(self.dir, self.config, data.config_sha256)
        self.progress = data.progress
        self._since = time.perf_counter()
        self.rng.bit_generator.state = data.rngs["loop"]
        self.explore_rng.bit_generator.state = data.rngs["explore"]
        try:
            if isinstance(self.parts.expert, OracleExpert) and "expert" in data.rngs:
                self.parts.expert.set_rng_state(data.rngs["expert"])
            if "domain" in data.rngs:
                self.parts.domain.set_rng_state(data.rngs["domain"])
        except (TypeError, ValueError, KeyError) as err:
            raise RunError(
                f"{path}: rngs.expert or rngs.domain is not a random generator's state "
                f"({type(err).__name__}: {err})"
            ) from None
        learner = self.parts.learner
        learner.dataset = data.dataset
        learner.transitions = data.transitions
        learner.sampler_memory = data.samplers
        learner.retrain()

    def resume(self) -> None:
        """Continue from the checkpoint: load it, and drop metrics written after it."""
        self.load()
        path = self.files.metrics
        lines = _counted_metrics(path, self.progress.metrics_lines)
        started_on = provenance.start_platform(self.files.build)  # checks build.json
        self.before_writing()
        remove_temporaries(*self.files.temporary_folders())  # writes the stopped run never finished
        if lines:
            self.last_eval = json.loads(lines[-1])
        atomic_write_text(path, "".join(lines))
        if started_on is not None and started_on != provenance.platform():
            log.warning(
                "this run started on platform %s and resumes on %s: their BLAS kernels "
                "round differently, so it will not equal an uninterrupted run (build.json "
                "records both)", started_on, provenance.platform(),
            )  # fmt: skip
        provenance.record_resume(self.files.build)  # last: a refused resume writes nothing

    def explore(self, on_progress: ProgressHook | None = None) -> None:
        """Episodes until the budget or the episode cap is reached."""
        try:
            self._explore(on_progress)
        except BaseException:
            self._abandon()
            raise

    def _abandon(self) -> None:
        """A run stopped by an error or Ctrl-C: stop the evaluation in flight, drop the
        checkpoint waiting for it (the one on disk matches the metrics on disk)."""
        if self._pending is not None:
            self._pending[0].cancel()
            self._pending = None
        self._deferred = None

    def _explore(self, on_progress: ProgressHook | None) -> None:
        """Episodes, each followed by its retraining (every ``retrain_every`` episodes,
        and after the last), evaluation and checkpoint. A checkpoint is written only
        after a retraining: a resumed run rebuilds its models from all the checkpoint's
        data, which are those models' data only then; a run stopped between retrainings
        goes on from the last one."""
        while not self._finished():
            self._episode()
            self.progress.episode += 1
            last = self._finished()
            retrains = last or self.progress.episode % self.config.retrain_every == 0
            if retrains:
                self.parts.learner.retrain()
                if self.config.effect_checks and self._check_effects():
                    self.parts.learner.retrain()
            self._write_learned()
            if last or self.progress.episode % self.config.eval_every == 0:
                self._settle()  # the evaluation before, and the checkpoint that waits for it
                self._evaluate()
            else:  # the query cost curve gets every episode's point, not only evaluations'
                self.progress.query_cost_between.append(
                    [self.progress.transitions, self.progress.query_cost]
                )
            self.progress.done = last
            if retrains:
                self._checkpoint()
            if on_progress is not None:
                on_progress(self.summary())
        if not self.progress.done:
            self.progress.done = True
            self._checkpoint()
        self._settle()

    # -- steps -----------------------------------------------------------------------------

    def _finished(self) -> bool:
        return (
            self.progress.transitions >= self.config.transitions
            or self.progress.episode >= self.max_episodes
        )

    def _episode(self) -> None:
        """Reset, then query and act up to h times; the state the last action reaches is
        queried too, so every state of the episode is one the expert may be asked about.

        An exception in the explorer's, the query policy's or the domain's call is an
        error naming the plugin and the call, and each answer is checked against the
        contracts (:mod:`apl.explore.contracts`): one that breaks one stops the run,
        naming the plugin."""
        parts = self.parts
        models = parts.learner.require_models()
        state = self._next_task().init
        atoms = all_ground_atoms(models.predicates, state.objects, self.config.repeated_objects)
        offered = frozenset(atoms)
        explorer = self.config.explorer_name
        plugin_call("explorers", explorer, "start", parts.explorer.start, state, models, self.rng)
        for step in range(parts.domain.horizon + 1):
            self._query(state, atoms, offered, models)
            if step == parts.domain.horizon or self.progress.transitions >= self.config.transitions:
                break
            action = plugin_call(
                "explorers", explorer, "next_action", parts.explorer.next_action, state, self.rng
            )
            if action is None:
                break
            fault = action_fault(action, state, parts.domain.controllers)
            if fault:
                raise PluginError(f"explorer plugin {explorer!r}: {fault}")
            nxt = plugin_call(
                "domains", self.config.domain, "simulate", parts.domain.simulate, state, action
            )
            parts.learner.transitions.append(Transition(state, action, nxt))
            self.progress.transitions += 1
            state = nxt

    def _position(self) -> Position:
        """Where the run stands, for a person answering as the expert."""
        episode = min(self.progress.episode + 1, self.max_episodes)
        return Position(
            episode, self.max_episodes, self.progress.transitions, self.config.transitions
        )

    def _next_task(self) -> Task:
        """The next episode's task: the exploration stream's next, or with
        ``explore_tasks`` one of the pool drawn uniformly with replacement (both from the
        checkpointed ``explore_rng``, so a resumed run draws what the stopped one would)."""
        if not self.config.explore_tasks:
            return self.parts.domain.sample_task("explore", self.explore_rng)
        return self._explore_pool[int(self.explore_rng.integers(self.config.explore_tasks))]

    @functools.cached_property
    def _explore_pool(self) -> list[Task]:
        """The fixed pool of ``explore_tasks`` exploration tasks: the first of the seeded
        exploration stream, drawn once per process (a resumed run draws the same ones)."""
        config = self.config
        return self.parts.domain.sample_tasks("explore", config.explore_tasks, config.seed)

    def _query(
        self, state: State, atoms: list[GroundAtom], offered: frozenset[GroundAtom], models: Models
    ) -> None:
        """Ask the expert what the query policy picks from ``atoms`` (``offered``, as a
        set); it is given a copy, so a policy that changes its list changes nothing here."""
        name = self.config.query_policy_name
        given = (state, list(atoms), models.interpretation, self.rng)
        query = plugin_call("query_policies", name, "__call__", self.parts.query_policy, *given)
        fault = query_fault(query, offered)
        if fault:
            raise PluginError(f"query policy plugin {name!r}: {fault}")
        self._ask(state, query)

    def _check_effects(self) -> bool:
        """Ask the expert about the learned operators' effects (:mod:`apl.explore.effects`);
        whether anything was asked, so that the models must be refitted."""
        learner = self.parts.learner
        queries = effect_queries(learner.partitions, learner.dataset, self.config.effect_checks)
        for state, atoms in queries:
            self._ask(state, atoms)
            self.progress.effect_check_queries += len(atoms)
        return bool(queries)

    def _ask(self, state: State, query: list[GroundAtom]) -> None:
        """Ask the expert about ``query`` in ``state``; count the cost per predicate."""
        if not query:
            return
        for atom, label in self.parts.expert.answer(state, query):
            self.parts.learner.dataset.add(state, atom, label)
        self.progress.query_cost += len(query)
        counts = self.progress.queries_per_predicate
        for atom in query:
            counts[atom.predicate.name] = counts.get(atom.predicate.name, 0) + 1

    def _effect_check_count(self) -> dict[str, int]:
        """The metrics line's share of the query cost that effect checks asked; absent
        from runs without them, so the paper's runs write the lines they always wrote."""
        if not self.config.effect_checks:
            return {}
        return {"effect_check_queries": self.progress.effect_check_queries}

    def _evaluate(self) -> None:
        """Start evaluating the current models on the test tasks; :meth:`_settle` writes
        the metrics line. The tasks are judged by ``config.eval_workers`` forked children
        beside the next episode (:mod:`apl.background`), unless ``config.background_eval``
        is off or the domain's simulator draws random numbers (transition noise):
        evaluating would then advance the generator that exploration goes on to use, and
        only this process's copy counts. A task's outcome does not depend on where or
        after which others it is judged, so neither setting changes a result, but for
        tasks a time limit decides: with both hardware threads busy a CPU second buys less
        work (docs/notes/2026-12-21-performance-s20-eval-workers.md).
        """
        assert self._pending is None, "settle the evaluation in flight first"
        learner = self.parts.learner
        header = {
            "episode": self.progress.episode,
            "transitions": self.progress.transitions,
            "query_cost": self.progress.query_cost,
            "queries_per_predicate": dict(sorted(self.progress.queries_per_predicate.items())),
            **self._effect_check_count(),
            "labelled_atoms": len(learner.dataset),
            "operators": len(learner.require_models().operators),
            "elapsed_s": round(self._elapsed(), 3),
        }
        if self.progress.query_cost_between:  # the episodes since the last line's
            header["query_cost_between"] = self.progress.query_cost_between
            self.progress.query_cost_between = []
        bilevel = learner.planner(self.parts.task_planner, self.parts.bilevel)
        domain = self.parts.domain
        one = functools.partial(
            judge,
            bilevel,
            simulate=domain.simulate,
            expert=domain.expert_interpretation(),
            seed=self.config.seed,
            max_steps=domain.max_eval_steps,
        )
        jobs = [functools.partial(one, task, i) for i, task in enumerate(self.test_tasks)]
        fork = self.config.background_eval and domain.rng_state() is None
        work = BackgroundMap(
            jobs,
            self.config.eval_workers,
            fork=fork,
            encode=dataclasses.asdict,
            decode=TaskOutcome.from_json,
            job_limit_s=judge_limit_s(self.config.timeout),
        )
        self._pending = (work, header, self.progress.metrics_lines)
        self.progress.metrics_lines += 1  # the line's place, counted by the next checkpoint

    def _elapsed(self) -> float:
        """Seconds this run has worked so far, over all its attempts (not the time stopped)."""
        return self.progress.elapsed_s + time.perf_counter() - self._since

    def _settle(self) -> None:
        """Wait for the evaluation in flight, write its metrics line, then the checkpoint
        that was waiting for it (a checkpoint counts the lines before it, so it may not
        reach the disk before its evaluation's line)."""
        if self._pending is not None:
            job, header, index = self._pending
            self._pending = None
            try:
                summary = summarize(job.result())
            except BackgroundError as err:
                raise RunError(f"evaluation at episode {header['episode']} failed: {err}") from None
            result = summary.to_json(with_outcomes=True) | {"eval_s": job.wall_s}
            self._write_metrics(header, result, index)
        if self._deferred is not None:
            atomic_write_text(self.files.checkpoint, self._deferred)
            self._deferred = None

    def _write_metrics(self, header: dict[str, Any], result: dict[str, Any], index: int) -> None:
        line = header | {
            "tasks": result["tasks"],
            "solved": result["solved"],
            "planning_failures": result["planning_failures"],
            "execution_failures": result["execution_failures"],
            "timeouts": result["timeouts"],
            "eval_s": round(result["eval_s"], 3),
        }
        if result["timeouts"]:
            log.warning(
                "episode %d: a time limit decided %d test task(s) (timeout in CPU seconds, or the "
                "wall clock's safety net); such outcomes can differ between machines (raise "
                "timeout, or lower max_samples)",
                header["episode"], result["timeouts"],
            )  # fmt: skip
        for outcome in result["outcomes"]:
            if outcome["failure"]:
                log.info(
                    "episode %d, test task %d: %s failure: %s",
                    header["episode"], outcome["index"], outcome["failure"], outcome["reason"],
                )  # fmt: skip
        path = self.files.metrics
        # only the lines before this one's place: a process killed between writing a line
        # and its checkpoint leaves one more, which the next attempt must not keep
        lines = path.read_text().splitlines(keepends=True) if path.exists() else []
        previous = "".join(lines[:index])
        atomic_write_text(path, previous + json.dumps(line, sort_keys=True) + "\n")
        self.last_eval = line

    def _write_learned(self) -> None:
        learner = self.parts.learner
        bilevel = learner.planner(self.parts.task_planner, self.parts.bilevel)
        atomic_write_text(self.files.learned_domain, bilevel.domain_text)
        for i, task in enumerate(self.test_tasks):
            name = f"task{i:03d}"
            atomic_write_text(self.files.problem(name), bilevel.problem_text(task, name))
        save_snapshot(self.dir, self.progress.episode, learner.require_models(), self.parts.domain)

    def _checkpoint(self) -> None:
        rngs: dict[str, Any] = {
            "loop": self.rng.bit_generator.state,
            "explore": self.explore_rng.bit_generator.state,
        }
        if isinstance(self.parts.expert, OracleExpert):
            rngs["expert"] = self.parts.expert.rng_state()
        domain_rng = self.parts.domain.rng_state()
        if domain_rng is not None:
            rngs["domain"] = domain_rng
        learner = self.parts.learner
        self.progress.elapsed_s = round(self._elapsed(), 3)
        self._since = time.perf_counter()
        text = ckpt.dumps(
            ckpt.Checkpoint(
                self.progress,
                rngs,
                learner.dataset,
                learner.transitions,
                learner.sampler_memory,
                ckpt.config_digest(self.config.to_json()),
            )
        )
        if self._deferred is not None:  # an older checkpoint still waits for its evaluation
            self._settle()
        if self._pending is not None:
            self._deferred = text
        else:
            atomic_write_text(self.files.checkpoint, text)

    def summary(self) -> dict[str, Any]:
        last = self.last_eval
        return {
            "run": str(self.dir),
            "domain": self.config.domain,
            "approach": self.config.approach,
            "episode": self.progress.episode,
            "transitions": self.progress.transitions,
            "query_cost": self.progress.query_cost,
            "solved": last.get("solved"),
            "tasks": last.get("tasks"),
            "done": self.progress.done,
        }


def episode_length(config: LearnConfig, domain: Domain) -> int:
    """The most transitions an episode of the lookahead explorer takes: the domain's
    horizon, or with ``episode_end = "plan"`` its plan's ``max_horizon`` steps where
    fewer (the default episode cap is the budget over this)."""
    if config.episode_end == "plan":
        return min(domain.horizon, config.max_horizon)
    return domain.horizon


def _counted_metrics(path: Path, counted: int) -> list[str]:
    """The first ``counted`` lines of ``path`` (metrics.jsonl), each refused unless it is a
    metrics record (:func:`apl.runfiles.metrics_line`); lines after them are not the run's."""
    raw = runfiles.read_bytes(path).splitlines(keepends=True) if path.exists() else []
    check_metrics_count(path, len(raw), counted)
    lines = []
    for number, line in enumerate(raw[:counted], start=1):
        where = f"{path}:{number}"
        text = runfiles.decode(line, where, lines=False)
        runfiles.metrics_line(runfiles.parse_json(text, where), where)
        lines.append(text.rstrip("\r\n") + "\n")  # the next line is written after it
    return lines


def check_metrics_count(path: Path, lines: int, counted: int) -> None:
    """Refuse a metrics.jsonl ``path`` of fewer ``lines`` than its checkpoint counts."""
    if lines < counted:
        raise RunError(
            f"{path} has {lines} line(s) but {RunDir(path.parent).checkpoint} counts "
            f"{counted}: lines were lost; restore the file from a backup, or start the run again"
        )


def counted_metrics(run_dir: Path, counted: int) -> list[str]:
    """The metrics lines a run's checkpoint counts, checked (see :meth:`Run.resume`)."""
    return _counted_metrics(RunDir(run_dir).metrics, counted)


class _RunLog(logging.Handler):
    """apl's log lines for ``RUN/log.txt``, held in memory until the run first writes
    (:meth:`begin`), then appended to the file; a run refused before that writes none.
    The file is opened with ``O_NOFOLLOW``: a link in its place is refused, not followed."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path
        self.held: list[str] = []
        self.stream: TextIO | None = None
        self.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))

    def begin(self) -> None:
        """Open log.txt for appending and write the lines held so far."""
        if self.stream is not None:
            return
        fd = open_no_follow(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
        self.stream = os.fdopen(fd, "a", encoding="utf-8")
        self.stream.writelines(self.held)
        self.stream.flush()
        self.held.clear()

    def emit(self, record: logging.LogRecord) -> None:
        try:
            line = self.format(record) + "\n"
            if self.stream is None:
                self.held.append(line)
            else:
                self.stream.write(line)
                self.stream.flush()
        except Exception:
            self.handleError(record)

    def close(self) -> None:
        if self.stream is not None:
            self.stream.close()
            self.stream = None
        self.held.clear()
        super().close()


@contextmanager
def run_log(run_dir: Path) -> Iterator[Callable[[], None]]:
    """While the block runs, apl's log messages go to ``RUN/log.txt`` from INFO up (each
    evaluation's failed tasks with their reasons, dropped ensemble members, samplers that
    could not be learned) and to stderr from WARNING up. The block gets the function that
    starts the file: lines logged before it is called are written then, and a block that
    never calls it (a refused resume) leaves log.txt as it was.

    A plugin's error that stops the run (a :class:`PluginError`: a classifier's, an
    explorer's, a query policy's) is logged with its traceback, the plugin's own frames
    included, to log.txt only: the command prints it as one line, and the traceback is
    where the plugin's author looks next.

    The log is appended to, so a resumed run's log follows the stopped one's; it is a
    record for people, not state: nothing reads it back, and it is not written atomically.
    """
    to_file = _RunLog(RunDir(run_dir).log)
    to_stderr = logging.StreamHandler()
    to_stderr.setLevel(logging.WARNING)
    to_stderr.addFilter(lambda record: record.exc_info is None)  # tracebacks: log.txt only
    logger = logging.getLogger("apl")
    level, propagate = logger.level, logger.propagate
    logger.setLevel(logging.INFO)
    logger.propagate = False  # a host's handlers (a Dask worker's) would echo every line
    logger.addHandler(to_file)
    logger.addHandler(to_stderr)
    try:
        yield to_file.begin
    except PluginError as err:
        log.error("the run stopped: %s", err, exc_info=True)
        raise
    finally:
        logger.removeHandler(to_file)
        logger.removeHandler(to_stderr)
        logger.setLevel(level)
        logger.propagate = propagate
        to_file.close()


@contextmanager
def open_run(
    run_dir: Path, registry: Registry, config: LearnConfig | None, *, trust: bool = False
) -> Iterator[Run]:
    """The run in ``run_dir``, started from ``config``, or with ``config`` None continued
    from its checkpoint as its config.json says (one stopped before its first checkpoint
    starts again; code that config.json names and the user has not is run only with
    ``trust``). Inside the block the folder is owned (:mod:`apl.runlock`) and apl's log
    goes to ``RUN/log.txt``; the domain is closed after it. Every plugin is built before
    anything is written. ``apl learn``, :func:`apl.learn` and each sweep cell run through here."""
    resume = config is None
    if config is None:
        config, parts = build_run(run_dir, registry, trust=trust, resumes=True)
    else:
        parts = build(config, registry, run_dir)
    try:
        with own(run_dir), run_log(run_dir) as begin_log:
            run = Run(config, run_dir, parts)
            run.before_writing = begin_log
            if resume and run.files.checkpoint.exists():
                run.resume()
            else:
                run.start()
            yield run
    finally:
        parts.domain.close()


def read_config(run_dir: Path) -> LearnConfig:
    """A run's config.json, read as a LearnConfig; first the run folder's files are checked
    to be its own regular files (:func:`apl.runfiles.check_folder`), so every command that
    reads a run refuses a folder, a FIFO or a link in place of one before it reads them."""
    path = RunDir(run_dir).config
    if not run_dir.is_dir() or (not path.exists() and not path.is_symlink()):
        raise RunError(f"{run_dir} is not a run directory (no config.json)")
    runfiles.check_folder(run_dir)
    data = runfiles.read_object(path, "settings")
    if "domain_options" not in data:  # an older build's run: the domain it was made with
        data["domain_options"] = LEGACY_DOMAIN_OPTIONS.get(str(data.get("domain")), {})
    return LearnConfig.from_mapping(data, source=str(path))


def read_checked(run_dir: Path) -> tuple[LearnConfig, ckpt.Progress | None]:
    """:func:`read_config`, and where the run has a checkpoint, that checkpoint's counters
    with its checksums checked and that it was made with this config (what ``apl report``
    and ``apl pddl --run`` read; a resume loads the whole checkpoint instead)."""
    config = read_config(run_dir)
    checkpoint = RunDir(run_dir).checkpoint
    if not checkpoint.exists() and not checkpoint.is_symlink():
        return config, None
    progress, digest = ckpt.read_progress(checkpoint)
    check_config_digest(run_dir, config, digest)
    return config, progress


def _config_digests(run_dir: Path, config: LearnConfig) -> set[str]:
    """The config digests the checkpoint of the run of ``config`` in ``run_dir`` may
    carry: of the config as this build writes it, and of config.json as it stands. They
    differ for a run an older build made, whose config.json lacks keys added since (read
    as their defaults, as :func:`config_changes` counts them); that run is not a changed
    config."""
    digests = {ckpt.config_digest(config.to_json())}
    try:
        stored = runfiles.read_json(RunDir(run_dir).config)
    except runfiles.RunFileError:  # read_config has said what is wrong with it
        return digests
    if isinstance(stored, dict):
        digests.add(ckpt.config_digest(stored))
    return digests


def check_config_digest(run_dir: Path, config: LearnConfig, digest: str | None) -> None:
    """Refuse a run whose checkpoint was made with another config than its config.json."""
    if digest not in _config_digests(run_dir, config):
        checkpoint = RunDir(run_dir).checkpoint
        raise RunError(
            f"{RunDir(run_dir).config}: not the config {checkpoint} was made with (it was "
            "changed since); restore it, or start a new run with the config you want"
        )


def config_changes(run_dir: Path, config: LearnConfig) -> list[str]:
    """How the run in ``run_dir`` was configured otherwise than ``config``, one
    "key: there, now" entry per key (empty when the same), for the sweep and the results
    folder, which refuse to mix two configs in one cell. The stored config is read through
    LearnConfig, so a key added after the run was made counts as its default there, as it
    does when the run resumes."""
    stored = json.loads(json.dumps(read_config(run_dir).to_json()))
    wanted = json.loads(json.dumps(config.to_json()))
    differ = sorted(k for k in stored.keys() | wanted.keys() if stored.get(k) != wanted.get(k))
    return [f"{k}: {stored.get(k)!r} there, {wanted.get(k)!r} now" for k in differ]


def build_run(
    run_dir: Path, registry: Registry, *, trust: bool = False, resumes: bool = False
) -> tuple[LearnConfig, Parts]:
    """A run's config, read from its config.json, and its parts; a plugin that config
    names but that cannot be built is an error naming the file. Code the config names
    that the user has not (see :func:`_trust_recorded_code`) is refused unless ``trust``;
    ``resumes`` says the run goes on, so its own planner runs."""
    config = read_config(run_dir)
    _trust_recorded_code(config, registry, run_dir, trust=trust, resumes=resumes)
    try:
        return config, build(config, registry, run_dir)
    except (RunError, runfiles.RunFileError):  # name their own files
        raise
    except (PluginError, ValueError) as err:  # a plugin refusing the options config.json gives
        raise PluginError(f"{run_dir / 'config.json'}: {err}") from None


def learned_planner(
    run_dir: Path,
    registry: Registry,
    task_planner: TaskPlanner,
    config: BilevelConfig,
    domain_file: Path | None = None,
    *,
    trust: bool = False,
) -> tuple[Domain, BilevelPlanner]:
    """A bilevel planner over a run's models, rebuilt from its checkpoint (code that the
    run's config.json names and the user has not is refused unless ``trust``).

    Retraining from the checkpoint's data is deterministic, so this gives the models the
    run ended with, without loading any pickled object. With ``domain_file``, the operators
    come from that PDDL file instead; each keeps the learned sampler of the operator with
    its name, and one with a new name samples uniformly within its controller's bounds,
    with a warning naming it (:func:`without_samplers`).
    """
    learn_config, parts = build_run(run_dir, registry, trust=trust)
    domain = parts.domain
    edited = None
    if domain_file is not None:  # read first: a malformed file is refused before retraining
        edited = read_domain_file(
            domain_file,
            types=domain.types,
            predicates=domain.predicates,
            controllers=domain.controllers,
        )
    Run(learn_config, run_dir, parts).load()
    models = parts.learner.require_models()
    if edited is not None:
        samplers = {op.name: op.sampler for op in models.operators}
        for line in without_samplers(str(domain_file), edited, sorted(samplers)):
            log.warning("%s", line)
        models = dataclasses.replace(
            models, operators=tuple(op.with_sampler(samplers.get(op.name)) for op in edited)
        )
    return domain, planner_for(parts.learner.world, models, task_planner, config)


def without_samplers(
    domain_file: str, operators: Sequence[Operator], learned: Sequence[str]
) -> list[str]:
    """One warning line for each operator of the edited ``domain_file`` that no learned
    operator (named ``learned``) shares its name with, renamed or new: it has no learned
    sampler, so it samples uniformly within its controller's bounds."""
    known = ", ".join(learned) or "none"
    return [
        f"{domain_file}: operator {op.name} has no learned sampler (no learned operator is "
        f"named {op.name}; the learned ones are {known}), so it samples uniformly within "
        f"{op.controller.name}'s bounds; keep a learned operator's name to keep its sampler"
        for op in operators
        if op.name not in learned
    ]


#: a domain's vocabulary: its types, predicates and controllers
Vocabulary = tuple[Any, Any, Any]


def read_learned_domain(
    run_dir: Path,
    config: LearnConfig,
    registry: Registry,
    vocabularies: dict[str, Vocabulary] | None = None,
) -> bytes:
    """The bytes of the run's learned/domain.pddl, refused in one line naming it unless it
    is a regular file of UTF-8 text that reads as a PDDL domain over the vocabulary of
    the run's domain (when ``registry`` has that domain; a drop-in domain not installed
    here is read as text only). ``vocabularies`` keeps each domain's vocabulary for the
    next call (a report reads many runs of one domain)."""
    path = RunDir(run_dir).learned_domain
    if not path.exists() and not path.is_symlink():
        raise RunError(f"{path} is missing: {run_dir} is not a learning run that has trained yet")
    data = runfiles.read_bytes(path)
    text = runfiles.decode(data, str(path))
    vocabulary = domain_vocabulary(registry, config.domain, vocabularies)
    if vocabulary is not None:
        types, predicates, controllers = vocabulary
        read_domain(
            text, types=types, predicates=predicates, controllers=controllers, source=str(path)
        )
    return data


def domain_vocabulary(
    registry: Registry, name: str, vocabularies: dict[str, Vocabulary] | None = None
) -> Vocabulary | None:
    """The types, predicates and controllers of the domain ``name``; None when
    ``registry`` has no such domain. ``vocabularies`` keeps them for the next call."""
    known = {} if vocabularies is None else vocabularies
    if name not in known and registry.has("domains", name):
        domain: Domain = registry.create("domains", name)
        known[name] = (domain.types, domain.predicates, domain.controllers)
        domain.close()
    return known.get(name)
