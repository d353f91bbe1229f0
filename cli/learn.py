"""``apl learn``: run the active learning loop, or resume a stopped run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import typer

from apl.config import LearnConfig

from .app import app
from .common import PluginsOption, fail, progress, registry


@app.command()
def learn(
    domain: str = typer.Option(None, help="Domain to learn in (default: pickplace1d)."),
    approach: str = typer.Option(
        None,
        help="main, glib, random-actions, no-actions, ask-all, ask-none, ask-randomly, "
        "no-explore (default: main).",
    ),
    explorer: str = typer.Option(None, help="Override the approach's explorer."),
    query_policy: str = typer.Option(None, help="Override the approach's query policy."),
    classifier: str = typer.Option(None, help="Predicate classifier plugin (default: ensemble)."),
    planner: str = typer.Option(None, help="Task planner plugin (default: portfolio)."),
    planner_command: str = typer.Option(None, help="Template for --planner command."),
    planner_memory: int = typer.Option(
        None, "--planner-memory", help="Memory cap in MiB of --planner command's process."
    ),
    seed: int = typer.Option(None, help="Seed of everything random (default: 0)."),
    transitions: int = typer.Option(
        None, help="Exploration budget in transitions (default: 1000)."
    ),
    eval_every: int = typer.Option(None, help="Evaluate every this many episodes (default: 1)."),
    eval_tasks: int = typer.Option(None, "--tasks", help="Evaluation tasks (default: 50)."),
    max_episodes: int = typer.Option(None, help="Cap on episodes (default: budget / horizon)."),
    label_noise: float = typer.Option(
        None, help="Flip each expert answer with this probability (default: 0)."
    ),
    transition_noise: float = typer.Option(
        None, help="Std of placed-block noise, PickPlace1D (default: 0)."
    ),
    expert: str = typer.Option(None, help="oracle or human (default: oracle)."),
    config: Path = typer.Option(None, help="TOML file with LearnConfig keys."),
    out: Path = typer.Option(None, help="Run directory (default: runs/DOMAIN-APPROACH-sSEED)."),
    resume: Path = typer.Option(None, help="Continue the stopped run in this directory."),
    as_json: bool = typer.Option(False, "--json", help="Print the final summary as JSON."),
    plugins: list[Path] = PluginsOption,
) -> None:
    """Learn predicates, operators and samplers by exploring and asking the expert."""
    from apl.api import open_run  # torch: seconds to import

    given: dict[str, Any] = {
        k: v
        for k, v in {
            "domain": domain,
            "approach": approach,
            "explorer": explorer,
            "query_policy": query_policy,
            "classifier": classifier,
            "planner": planner,
            "planner_command": planner_command,
            "planner_memory_mb": planner_memory,
            "seed": seed,
            "transitions": transitions,
            "eval_every": eval_every,
            "eval_tasks": eval_tasks,
            "max_episodes": max_episodes,
            "label_noise": label_noise,
            "transition_noise": transition_noise,
            "expert": expert,
        }.items()
        if v is not None
    }
    if resume is not None:
        spelled = {"eval_tasks": "--tasks", "planner_memory_mb": "--planner-memory"}
        flags = [spelled.get(k, f"--{k.replace('_', '-')}") for k in given]
        flags += [f for f, v in (("--config", config), ("--out", out)) if v is not None]
        if flags:
            fail(
                f"--resume continues {resume} as its config.json says, so {', '.join(flags)} "
                "would be ignored; drop them (to change a run, start a new one)"
            )
        cfg, run_dir = None, resume
    else:
        base = LearnConfig.from_toml(config).to_json() if config is not None else {}
        cfg = LearnConfig.from_mapping({**base, **given})
        run_dir = out or Path("runs") / f"{cfg.domain}-{cfg.approach}-s{cfg.seed}"
    with open_run(run_dir, registry(plugins), cfg) as run:  # cfg None: resume run_dir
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
