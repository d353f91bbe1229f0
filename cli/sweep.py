"""``apl sweep``: one learning run per (domain, approach, seed), on a Dask cluster."""

from __future__ import annotations

import logging
import os
import sys
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from apl.config import APPROACHES, PAPER_APPROACHES, LearnConfig

from .app import app
from .common import PluginsOption, registry
from .options import (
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
    from_command_line,
    plugin_names,
    profile_option,
    with_planner_flags,
)

if TYPE_CHECKING:
    from apl.sweep import Cell, Status


#: sweep's parameters that set LearnConfig keys, each named as its key
_KEYS = ("transitions", "eval_every", "eval_tasks", "max_episodes", "explorer", "query_policy",
         "classifier", "planner", "label_noise", "transition_noise", "profile")  # fmt: skip


@app.command()
def sweep(
    ctx: typer.Context,
    domains: str = typer.Option(
        "pickplace1d", help=f"Comma-separated domains: {', '.join(plugin_names('domains'))}."
    ),
    approaches: str = typer.Option(
        ",".join(PAPER_APPROACHES),
        help=f"Comma-separated approaches (the paper's seven): {', '.join(APPROACHES)}.",
    ),
    seeds: str = typer.Option("0-9", help="Seeds: 0-9, 3 or 0,2,5-7."),
    out: Path = typer.Option(Path("runs/sweep"), help="Folder of the runs and sweep.json."),
    results: Path = typer.Option(
        None,
        help="Results folder (e.g. results): skip cells already there, add each as it ends.",
    ),
    scheduler: str = typer.Option(
        None,
        show_default="a local cluster",
        help="A running Dask scheduler, tcp://HOST:PORT.",
    ),
    workers: int = typer.Option(
        None,
        min=1,
        show_default="the usable cores",
        help="Worker processes of the local cluster.",
    ),
    transitions: int = TransitionsOption,
    eval_every: int = EvalEveryOption,
    eval_tasks: int = EvalTasksOption,
    max_episodes: int | None = MaxEpisodesOption,
    explorer: str | None = ExplorerOption,
    query_policy: str | None = QueryPolicyOption,
    classifier: str = ClassifierOption,
    planner: str = PlannerOption,
    planner_command: str | None = PlannerCommandOption,  # these two: planner_flags(ctx)
    planner_memory: int | None = PlannerMemoryOption,
    label_noise: float = LabelNoiseOption,
    transition_noise: float = TransitionNoiseOption,
    profile: str | None = profile_option(),
    config: Path = ConfigOption,
    plugins: list[Path] = PluginsOption,
) -> None:
    """Run every (domain, approach, seed) cell; re-running skips done runs, resumes stopped.

    With --results, a cell whose results are already in that folder (same config) is not
    run, and each run that ends is added there at once (see apl/results.py).
    """
    # imported here, not at the top: Dask and torch take seconds to import, which every
    # other apl command (and --help) would pay for
    from apl.loop import check_plugin_options
    from apl.sweep import (
        add_to_results,
        check_plugins,
        expand,
        parse_list,
        parse_seeds,
        results_record,
        split_results,
        write_summary,
    )

    given = from_command_line(ctx, {k: k for k in _KEYS})
    base: dict[str, Any] = LearnConfig.read_toml(config) if config is not None else {}
    cells = expand(
        parse_list("domain", domains),
        parse_list("approach", approaches),
        parse_seeds(seeds),
        with_planner_flags(ctx, {**base, **given}),
        out,
    )
    plugin_dirs = [str(p.resolve()) for p in plugins or []]
    reg = registry(plugins)
    check_plugins(cells, reg)
    for cell in cells:  # the options a cell's plugins do not take, before any run starts
        check_plugin_options(cell.config, reg)
    kept: list[dict[str, Any]] = []
    if results is not None:
        cells, there = split_results(cells, results)
        kept = [results_record(c, results) for c in there]
        typer.echo(f"sweep: {_plural(len(there), 'cell')} already in {results}, skipped", err=True)
    typer.echo(f"sweep: {_plural(len(cells), 'run')} into {out}", err=True)
    start = time.perf_counter()
    on_record = add_to_results(results) if results is not None else None
    records = _run(cells, plugin_dirs, scheduler, workers, on_record) if cells else []
    out.mkdir(parents=True, exist_ok=True)
    path = write_summary(out, kept + records, time.perf_counter() - start)
    failed = [r for r in records if r["status"] == "failed"]
    for record in failed:
        typer.echo(f"  failed {record['run']}: {record['error']}", err=True)
    for record in records:
        if "results_error" in record:
            typer.echo(f"  not added {record['run']}: {record['results_error']}", err=True)
    added = sum("results" in r for r in records)
    into = f", {added} added to {results}" if results is not None else ""
    typer.echo(f"{len(records) - len(failed)} done, {len(failed)} failed{into}; summary in {path}")
    if failed:
        raise typer.Exit(1)


def _run(
    cells: list[Cell],
    plugin_dirs: list[str],
    scheduler: str | None,
    workers: int | None,
    on_record: Callable[[Cell, dict[str, Any]], dict[str, Any]] | None,
) -> list[dict[str, Any]]:
    """The cells' records, run on the given scheduler or a local cluster started here."""
    import dask
    from distributed import Client, LocalCluster

    from apl.sweep import run_sweep

    with ExitStack() as stack:
        if scheduler is not None:
            client = stack.enter_context(Client(scheduler, timeout="30s"))
        else:
            # one run per worker at a time: the others wait on the scheduler for whichever
            # worker frees first, instead of queueing behind an hours-long run
            stack.enter_context(dask.config.set({"distributed.scheduler.worker-saturation": 1.0}))
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=workers or _usable_cores(),
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                )
            )
            client = stack.enter_context(Client(cluster))
        records = run_sweep(client, cells, plugin_dirs, on_status=_LiveView(), on_record=on_record)
        # A worker that imported torch takes seconds to exit (1.2 s for torch alone, here),
        # past which the nanny kills it with a warning; the results are in by then.
        logging.getLogger("distributed.nanny").setLevel(logging.ERROR)
    return records


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _usable_cores() -> int:
    """The cores this process may run on (its affinity, where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


class _LiveView:
    """One refreshed line on a terminal. Elsewhere (logs, CI) a line per change of counts,
    and between changes one every ``every_s`` seconds while the running runs advance, so a
    log of a sweep whose cells take an hour each still shows their transitions."""

    def __init__(
        self,
        tty: bool | None = None,
        every_s: float = 60.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.every_s = every_s
        self.clock = clock
        self.last: tuple[int, int, int, int] | None = None
        self.last_at = -float("inf")

    def __call__(self, status: Status) -> None:
        if self.tty:
            finished = status.done + status.failed == status.total
            sys.stderr.write("\r\x1b[2K" + status.line() + ("\n" if finished else ""))
        else:
            state = (status.done, status.running, status.failed, status.transitions)
            now = self.clock()
            if (
                self.last is None
                or state[:3] != self.last[:3]
                or (state != self.last and now - self.last_at >= self.every_s)
            ):
                sys.stderr.write(status.line() + "\n")
                self.last, self.last_at = state, now
        sys.stderr.flush()
