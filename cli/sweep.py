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

from apl.config import PAPER_APPROACHES, LearnConfig

from .app import app
from .common import PluginsOption, registry

if TYPE_CHECKING:
    from apl.sweep import Cell, Status


@app.command()
def sweep(
    domains: str = typer.Option("pickplace1d", help="Comma-separated domains."),
    approaches: str = typer.Option(
        ",".join(PAPER_APPROACHES), help="Comma-separated approaches (the paper's seven)."
    ),
    seeds: str = typer.Option("0-9", help="Seeds: 0-9, 3 or 0,2,5-7."),
    out: Path = typer.Option(Path("runs/sweep"), help="Folder of the runs and sweep.json."),
    results: Path = typer.Option(
        None,
        help="Results folder (e.g. results): skip cells already there, add each as it ends.",
    ),
    scheduler: str = typer.Option(
        None,
        help="A running Dask scheduler, tcp://HOST:PORT (default: a local cluster).",
    ),
    workers: int = typer.Option(
        None, min=1, help="Worker processes of the local cluster (default: the usable cores)."
    ),
    transitions: int = typer.Option(None, help="Exploration budget, transitions (default: 1000)."),
    eval_every: int = typer.Option(None, help="Evaluate every this many episodes (default: 1)."),
    eval_tasks: int = typer.Option(None, "--tasks", help="Evaluation tasks (default: 50)."),
    max_episodes: int = typer.Option(None, help="Cap on episodes (default: budget / horizon)."),
    classifier: str = typer.Option(None, help="Predicate classifier plugin (default: ensemble)."),
    planner: str = typer.Option(None, help="Task planner plugin (default: portfolio)."),
    planner_command: str = typer.Option(None, help="Template for --planner command."),
    label_noise: float = typer.Option(
        None, help="Flip each expert answer with this probability (default: 0)."
    ),
    transition_noise: float = typer.Option(
        None, help="Std of placed-block noise, PickPlace1D (default: 0)."
    ),
    config: Path = typer.Option(None, help="TOML file with LearnConfig keys."),
    plugins: list[Path] = PluginsOption,
) -> None:
    """Run every (domain, approach, seed) cell; re-running skips done runs, resumes stopped.

    With --results, a cell whose results are already in that folder (same config) is not
    run, and each run that ends is added there at once (see apl/results.py).
    """
    # imported here, not at the top: Dask and torch take seconds to import, which every
    # other apl command (and --help) would pay for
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

    given = {
        k: v
        for k, v in {
            "transitions": transitions,
            "eval_every": eval_every,
            "eval_tasks": eval_tasks,
            "max_episodes": max_episodes,
            "classifier": classifier,
            "planner": planner,
            "planner_command": planner_command,
            "label_noise": label_noise,
            "transition_noise": transition_noise,
        }.items()
        if v is not None
    }
    base: dict[str, Any] = LearnConfig.from_toml(config).to_json() if config is not None else {}
    cells = expand(
        parse_list("domain", domains),
        parse_list("approach", approaches),
        parse_seeds(seeds),
        {**base, **given},
        out,
    )
    plugin_dirs = [str(p.resolve()) for p in plugins or []]
    check_plugins(cells, registry(plugins))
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
    """One refreshed line on a terminal; elsewhere (logs, CI) a line per change of counts."""

    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last: tuple[int, int, int] | None = None

    def __call__(self, status: Status) -> None:
        counts = (status.done, status.running, status.failed)
        finished = status.done + status.failed == status.total
        if self.tty:
            sys.stderr.write("\r\x1b[2K" + status.line() + ("\n" if finished else ""))
        elif counts != self.last:
            sys.stderr.write(status.line() + "\n")
        sys.stderr.flush()
        self.last = counts
