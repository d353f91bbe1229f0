"""``apl learn``: run the active learning loop, or resume a stopped run."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from apl.config import APPROACHES, EXPERTS, LearnConfig
from apl.planning.clock import WALL_FACTOR

from .app import app
from .common import PluginsOption, ProgressLines, TrustRunOption, fail, registry
from .options import (
    PLANNER_FLAGS,
    ClassifierOption,
    ConfigOption,
    EvalEveryOption,
    EvalTasksOption,
    ExplorerOption,
    LabelNoiseOption,
    MaxEpisodesOption,
    PlannerCommandOption,
    PlannerMemoryOption,
    PlannerOption,
    QueryPolicyOption,
    TransitionNoiseOption,
    TransitionsOption,
    fixed_choice,
    from_command_line,
    learn_option,
    plugin_choice,
    profile_option,
    with_planner_flags,
)

if TYPE_CHECKING:
    from apl.loop import Run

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
    explorer: str | None = ExplorerOption,
    query_policy: str | None = QueryPolicyOption,
    classifier: str = ClassifierOption,
    planner: str = PlannerOption,
    planner_command: str | None = PlannerCommandOption,  # these two: planner_flags(ctx)
    planner_memory: int | None = PlannerMemoryOption,
    seed: int = learn_option("seed", help="Seed of everything random."),
    transitions: int = TransitionsOption,
    eval_every: int = EvalEveryOption,
    eval_tasks: int = EvalTasksOption,
    timeout: float = learn_option(
        "timeout",
        help=f"Planning CPU seconds per test task (the wall clock stops it at {WALL_FACTOR:g}x).",
    ),
    n_abstract: int = learn_option("n_abstract", help="Abstract plans to try per task."),
    n_samples: int = learn_option("n_samples", help="Sampler tries per plan step."),
    max_samples: int = learn_option(
        "max_samples", help="Refinement samples per task: the work budget that decides it."
    ),
    max_episodes: int | None = MaxEpisodesOption,
    label_noise: float = LabelNoiseOption,
    transition_noise: float = TransitionNoiseOption,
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
    """Learn predicates, operators and samplers by exploring and asking the expert.

    Each episode prints a progress line on stderr (after a bar on a terminal), and the
    final evaluation a last one; --json prints none."""
    started = time.monotonic()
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
        report = LearnProgress(run, ProgressLines(cfg.transitions, quiet=as_json), started)
        run.explore(on_progress=report.episode)
        report.final()
    summary = run.summary()
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        typer.echo(
            f"{run_dir}: {summary['transitions']} transitions, query cost "
            f"{summary['query_cost']}, solved {summary['solved']}/{summary['tasks']}"
        )


class LearnProgress:
    """The progress lines of a learning run: one after each episode (:meth:`episode`),
    then one for the final evaluation (:meth:`final`).

    Each says the episode and the transitions done of their caps, the time since the
    command ``started`` and the time left (ETA: at the pace of this command's episodes, to
    whichever cap comes first), the query cost and what the last episode added to it, and
    the solved tasks of the latest evaluation written to metrics.jsonl, with its episode
    (an evaluation runs beside the next episode, so its figure lands one episode later)."""

    def __init__(
        self,
        run: Run,
        lines: ProgressLines,
        started: float,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.run = run
        self.lines = lines
        self.started = started
        self.clock = clock
        self.explored_from = (clock(), run.progress.episode, run.progress.transitions)
        self.query_cost = run.progress.query_cost

    def episode(self, summary: Mapping[str, Any]) -> None:
        """Show the line of the episode that ``summary`` (:meth:`Run.summary`) follows."""
        added = summary["query_cost"] - self.query_cost
        self.query_cost = summary["query_cost"]
        line = (
            f"{self._head()}: {self._counts(summary)}, {self._times(summary)}, "
            f"query cost {summary['query_cost']} (+{added}), {self._solved()}"
        )
        self.lines.show(line, summary["transitions"])

    def final(self) -> None:
        """Print the line of the final evaluation (the last metrics line)."""
        summary = self.run.summary()
        elapsed = clock_time(self.clock() - self.started)
        self.lines.end(
            f"{self._head()}: final evaluation: {self._solved()}; {self._counts(summary)}, "
            f"query cost {summary['query_cost']}, {elapsed} elapsed"
        )

    def _head(self) -> str:
        return f"{self.run.config.domain} {self.run.config.approach}"

    def _counts(self, summary: Mapping[str, Any]) -> str:
        return (
            f"episode {summary['episode']}/{self.run.max_episodes}, "
            f"transitions {summary['transitions']}/{self.run.config.transitions}"
        )

    def _times(self, summary: Mapping[str, Any]) -> str:
        now = self.clock()
        since, episode, transitions = self.explored_from
        pace = now - since
        left = [
            pace / (summary[key] - start) * (cap - summary[key])
            for key, start, cap in (
                ("episode", episode, self.run.max_episodes),
                ("transitions", transitions, self.run.config.transitions),
            )
            if summary[key] > start
        ]
        eta = clock_time(max(min(left), 0.0)) if left else "?"
        return f"{clock_time(now - self.started)} elapsed, ETA {eta}"

    def _solved(self) -> str:
        last = self.run.last_eval
        return f"solved {last['solved']}/{last['tasks']} at episode {last['episode']}"


def clock_time(seconds: float) -> str:
    """``seconds`` as M:SS, or H:MM:SS from an hour up."""
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"
