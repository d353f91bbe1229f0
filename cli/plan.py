"""``apl plan`` and ``apl pddl``: solve evaluation tasks and show the PDDL a planner sees."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from apl.config import MAX_TASKS, LearnConfig
from apl.domain import Domain
from apl.evaluation import EvaluationSummary, TaskOutcome, evaluate
from apl.io import atomic_write_json, atomic_write_text
from apl.owned import Kind, check, claim, refuse_links
from apl.planning.bilevel import BilevelConfig, BilevelPlanner
from apl.planning.clock import WALL_FACTOR
from apl.planning.oracle import oracle_planner
from apl.planning.planner import TaskPlanner
from apl.registry import Registry
from apl.structs import Task

from .app import app
from .common import PluginsOption, TrustRunOption, fail, progress, registry
from .options import PlannerCommandOption, PlannerMemoryOption, planner_flags, plugin_choice

#: the paper's planning settings, whose values the options default to
_PLANNING = BilevelConfig()


def make_domain(reg: Registry, name: str) -> Domain:
    domain = reg.create("domains", name)
    if not isinstance(domain, Domain):
        fail(f"domain plugin {name!r} does not build an apl.domain.Domain")
    return domain


def make_planner(reg: Registry, name: str, options: dict[str, Any] | None = None) -> TaskPlanner:
    """The planner plugin ``name`` with ``options``; one it refuses is an error naming it."""
    planner: TaskPlanner = reg.create("planners", name, **(options or {}))
    return planner


@app.command()
def plan(
    ctx: typer.Context,
    domain: str = typer.Option("pickplace1d", **plugin_choice("domains", "Domain to plan in")),
    oracle: bool = typer.Option(False, "--oracle", help="Plan with the reference abstractions."),
    run: Path = typer.Option(None, "--run", help="Plan with the models of this learning run."),
    domain_file: Path = typer.Option(
        None, help="With --run: plan with this (edited) PDDL domain instead of the learned one."
    ),
    planner: str = typer.Option("portfolio", **plugin_choice("planners", "Task planner")),
    planner_command: str | None = PlannerCommandOption,  # these two: planner_flags(ctx)
    planner_memory: int | None = PlannerMemoryOption,
    tasks: int | None = typer.Option(
        None,
        min=1,
        max=MAX_TASKS,
        show_default=f"{LearnConfig.eval_tasks}; with --run, the run's own eval_tasks",
        help="Number of evaluation tasks.",
    ),
    seed: int | None = typer.Option(
        None,
        show_default="0; with --run, the run's own seed",
        help="Seed of the evaluation task stream and the samplers.",
    ),
    timeout: float = typer.Option(
        _PLANNING.timeout,
        min=0.001,
        help=f"Planning CPU seconds per task (the wall clock stops it at {WALL_FACTOR:g}x).",
    ),
    n_abstract: int = typer.Option(
        _PLANNING.n_abstract, min=1, help="Abstract plans to try per task."
    ),
    n_samples: int = typer.Option(_PLANNING.n_samples, min=1, help="Sampler tries per plan step."),
    max_samples: int = typer.Option(
        _PLANNING.max_samples,
        min=1,
        help="Refinement samples per task: the work budget that decides it.",
    ),
    out: Path = typer.Option(
        None,
        help="Folder for domain.pddl, problems/taskNNN.pddl, each plan found "
        "(plans/taskNNN.plan, its continuous actions in actions/taskNNN.json) and results.json.",
    ),
    as_json: bool = typer.Option(
        False, "--json", help="Print one JSON object, with each task's outcome and plan."
    ),
    plugins: list[Path] = PluginsOption,
    trust_run: bool = TrustRunOption,
) -> None:
    """Solve the evaluation tasks of a domain with bilevel planning."""
    if oracle == (run is not None):
        fail("give exactly one of --oracle (reference abstractions) or --run RUN (learned ones)")
    if domain_file is not None and run is None:
        fail("--domain-file needs --run RUN: its operators need that run's predicates and samplers")
    if trust_run and run is None:
        fail("--trust-run goes with --run RUN: it lets that run's config.json name code")
    if out is not None:
        check(out, PLAN)  # before any work; claimed when the plans are written
    reg = registry(plugins)
    task_planner = make_planner(reg, planner, planner_flags(ctx))
    config = BilevelConfig(n_abstract, n_samples, timeout, max_samples)
    if run is not None:
        from apl.loop import learned_planner, read_config

        dom, bilevel = learned_planner(run, reg, task_planner, config, domain_file, trust=trust_run)
        domain = dom.name
        made = read_config(run)
        tasks = made.eval_tasks if tasks is None else tasks
        seed = made.seed if seed is None else seed
    else:
        dom = make_domain(reg, domain)
        bilevel = oracle_planner(dom, task_planner, config)
    seed = 0 if seed is None else seed
    test_tasks = dom.sample_tasks("test", LearnConfig.eval_tasks if tasks is None else tasks, seed)
    with progress(f"planning {domain}", len(test_tasks), as_json) as bar:

        def tick(_: TaskOutcome) -> None:
            bar.update(1)

        summary = evaluate(
            bilevel,
            test_tasks,
            simulate=dom.simulate,
            expert=dom.expert_interpretation(),
            seed=seed,
            max_steps=dom.max_eval_steps,
            on_task=tick,
        )
    if out is not None:
        write_plans(out, bilevel, test_tasks, summary)
    dom.close()
    report = {
        "domain": domain,
        "planner": planner,
        "seed": seed,
        **summary.to_json(with_outcomes=True),
    }
    if out is not None:
        atomic_write_json(out / "results.json", report)
    if as_json:
        typer.echo(json.dumps(report))
        return
    typer.echo(f"{'domain':<22}{domain}\n{'planner':<22}{planner}")
    for key in ("tasks", "solved", "planning_failures", "execution_failures"):
        typer.echo(f"{key.replace('_', ' '):<22}{report[key]}")
    typer.echo(f"{'median task seconds':<22}{summary.median_task_s:.4f}")
    for outcome in summary.outcomes:
        if not outcome.solved:
            typer.echo(f"  task {outcome.index}: {outcome.failure} failure: {outcome.reason}")


#: what ``apl plan --out`` writes in its folder
_PLAN_FILES = ("domain.pddl", "problems", "plans", "actions", "results.json")


def _legacy_plans(folder: Path) -> bool:
    """A plan folder written before the marker: only what ``apl plan --out`` writes, with
    a results.json that is apl's (an object with the planner and each task's outcome)."""
    results = folder / "results.json"
    if {p.name for p in folder.iterdir()} - set(_PLAN_FILES) or results.is_symlink():
        return False
    try:
        if not results.is_file() or results.stat().st_size > 100_000_000:
            return False
        data = json.loads(results.read_bytes())
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and {"planner", "outcomes"} <= data.keys()


#: a plan folder, the ``--out`` of ``apl plan``
PLAN = Kind("plan", "--out", _legacy_plans)


def write_plans(
    out: Path, bilevel: BilevelPlanner, tasks: list[Task], summary: EvaluationSummary
) -> None:
    """The PDDL a planner reads and each plan found: domain.pddl, problems/taskNNN.pddl,
    and for each task with a refined plan (solved or not), plans/taskNNN.plan (one
    ``(action arg ...)`` step a line, as plan validators read it) and actions/taskNNN.json.

    The domain and problems are apl's, without the distinct-object preconditions the
    planner is also given (apl.planning.distinct); the plans are valid in both.
    ``out`` is apl's own plan folder, new, empty or written by ``apl plan`` before
    (:mod:`apl.owned`); a folder of the user's was refused before planning began.
    """
    claim(out, PLAN)
    refuse_links(out, [out / name for name in _PLAN_FILES])
    atomic_write_text(out / "domain.pddl", bilevel.domain_text)
    for task, outcome in zip(tasks, summary.outcomes, strict=True):
        name = f"task{outcome.index:03d}"
        atomic_write_text(out / "problems" / f"{name}.pddl", bilevel.problem_text(task, name))
        if outcome.failure != "planning":
            atomic_write_text(
                out / "plans" / f"{name}.plan", "".join(f"{step}\n" for step in outcome.plan)
            )
            atomic_write_json(out / "actions" / f"{name}.json", outcome.actions)


@app.command()
def pddl(
    domain: str = typer.Option(
        "pickplace1d", **plugin_choice("domains", "With --oracle: the domain to print")
    ),
    oracle: bool = typer.Option(False, "--oracle", help="Print the reference operators."),
    run: Path = typer.Option(
        None, "--run", help="Print this learning run's learned operators (RUN/learned/domain.pddl)."
    ),
    plugins: list[Path] = PluginsOption,
) -> None:
    """Print a domain's reference operators, or a run's learned ones, as a PDDL domain file."""
    if oracle == (run is not None):
        fail("give exactly one of --oracle (reference operators) or --run RUN (learned ones)")
    reg = registry(plugins)
    if run is not None:
        from apl.loop import read_checked, read_learned_domain

        text = read_learned_domain(run, read_checked(run)[0], reg).decode("utf-8")
        typer.echo(text, nl=False)
        return
    dom = make_domain(reg, domain)
    from apl.pddl.writer import domain_pddl

    typer.echo(
        domain_pddl(dom.name, dom.types, dom.predicates, dom.reference_operators()), nl=False
    )
    dom.close()
