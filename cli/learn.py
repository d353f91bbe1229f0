"""``apl learn``: run the active learning loop, or resume a stopped run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from apl.config import APPROACHES, EXPERTS, LearnConfig
from apl.planning.clock import WALL_FACTOR

from .app import app
from .common import PluginsOption, TrustRunOption, fail, progress, registry
from .options import (
    PLANNER_FLAGS,
    ConfigOption,
    PlannerCommandOption,
    PlannerMemoryOption,
    fixed_choice,
    from_command_line,
    learn_option,
    plugin_choice,
    profile_option,
    with_planner_flags,
)

#: learn's parameters that set LearnConfig keys, and the keys
_KEYS = {k: k for k in ("domain", "approach", "explorer", "query_policy", "classifier",
                        "planner", "seed", "transitions", "eval_every", "eval_tasks", "timeout",
                        "n_abstract", "n_samples", "max_samples", "max_episodes", "label_noise",
                        "transition_noise", "expert", "profile")}  # fmt: skip


@app.command()
def learn(
    ctx: typer.Context,
    domain: str = learn_option("domain", **plugin_choice("domains", "Domain to learn in")),
    approach: str = learn_option("approach", **fixed_choice(tuple(APPROACHES), "Approach")),
    explorer: str | None = learn_option(
        "explorer", show_default="the approach's", **plugin_choice("explorers", "Explorer")
    ),
    query_policy: str | None = learn_option(
        "query_policy",
        show_default="the approach's",
        **plugin_choice("query_policies", "Query policy"),
    ),
    classifier: str = learn_option(
        "classifier", **plugin_choice("classifiers", "Predicate classifier")
    ),
    planner: str = learn_option("planner", **plugin_choice("planners", "Task planner")),
    planner_command: str | None = PlannerCommandOption,  # these two: planner_flags(ctx)
    planner_memory: int | None = PlannerMemoryOption,
    seed: int = learn_option("seed", help="Seed of everything random."),
    transitions: int = learn_option("transitions", help="Exploration budget in transitions."),
    eval_every: int = learn_option("eval_every", help="Evaluate every this many episodes."),
    eval_tasks: int = learn_option("eval_tasks", "--tasks", help="Evaluation tasks."),
    timeout: float = learn_option(
        "timeout",
        help=f"Planning CPU seconds per test task (the wall clock stops it at {WALL_FACTOR:g}x).",
    ),
    n_abstract: int = learn_option("n_abstract", help="Abstract plans to try per task."),
    n_samples: int = learn_option("n_samples", help="Sampler tries per plan step."),
    max_samples: int = learn_option(
        "max_samples", help="Refinement samples per task: the work budget that decides it."
    ),
    max_episodes: int | None = learn_option(
        "max_episodes", show_default="budget / horizon", help="Cap on episodes."
    ),
    label_noise: float = learn_option(
        "label_noise", help="Flip each expert answer with this probability."
    ),
    transition_noise: float = learn_option(
        "transition_noise", help="Std of placed-block noise, PickPlace1D."
    ),
    expert: str = learn_option("expert", **fixed_choice(EXPERTS, "Expert")),
    profile: str | None = profile_option(),
    config: Path = ConfigOption,
    out: Path = typer.Option(
        None, show_default="runs/DOMAIN-APPROACH-sSEED", help="Run directory."
    ),
    resume: Path = typer.Option(None, help="Continue the stopped run in this directory."),
    as_json: bool = typer.Option(False, "--json", help="Print the final summary as JSON."),
    plugins: list[Path] = PluginsOption,
    trust_run: bool = TrustRunOption,
) -> None:
    """Learn predicates, operators and samplers by exploring and asking the expert."""
    from apl.api import open_run  # torch: seconds to import

    given = from_command_line(ctx, _KEYS)
    if resume is not None:
        given_params = [*given, *(p for p in PLANNER_FLAGS if ctx.params.get(p) is not None)]
        spelled = {"eval_tasks": "--tasks"}
        flags = [spelled.get(k, f"--{k.replace('_', '-')}") for k in given_params]
        flags += [f for f, v in (("--config", config), ("--out", out)) if v is not None]
        if flags:
            fail(
                f"--resume continues {resume} as its config.json says, so {', '.join(flags)} "
                "would be ignored; drop them (to change a run, start a new one)"
            )
        cfg, run_dir = None, resume
    else:
        base = LearnConfig.read_toml(config) if config is not None else {}
        cfg = LearnConfig.from_mapping(with_planner_flags(ctx, {**base, **given}))
        run_dir = out or Path("runs") / f"{cfg.domain}-{cfg.approach}-s{cfg.seed}"
    if trust_run and resume is None:
        fail("--trust-run goes with --resume RUN: it lets that run's config.json name code")
    with open_run(run_dir, registry(plugins), cfg, trust=trust_run) as run:  # cfg None: resume
        cfg = run.config
        with progress(f"learning {cfg.domain}", cfg.transitions, as_json) as bar:
            bar.update(run.progress.transitions)

            def tick(summary: dict[str, Any]) -> None:
                bar.label = (
                    f"{cfg.domain} {cfg.approach}: queries {summary['query_cost']}, "
                    f"solved {summary['solved']}/{summary['tasks']}"
                )
                bar.update(summary["transitions"] - bar.pos)

            run.explore(on_progress=tick)
    summary = run.summary()
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo(
            f"{run_dir}: {summary['transitions']} transitions, query cost "
            f"{summary['query_cost']}, solved {summary['solved']}/{summary['tasks']}"
        )
