"""Sweeps: a grid of learning runs (domains × approaches × seeds) executed on Dask.

Each cell of the grid is one ``apl learn`` run in its own directory,
``OUT/<domain>/<approach>/seed<k>/``, and one Dask task: :func:`run_cell`, a top-level
function, so any worker that can import apl can run it. The run directory is the only
state: a task starts the run when the directory holds no checkpoint, resumes it when the
checkpoint says it is not done, and does nothing when it is. So re-running a sweep skips
finished runs and continues stopped ones, and the run of a worker that died is continued
by whichever worker Dask hands the task to next. This asks that every worker and the
client see OUT at the same path (one machine, or a shared filesystem on a cluster).

Failures are kept per cell: an exception inside a run becomes a failed record with its
error and traceback (runs are deterministic, so running it again at once would fail
again), and the other runs go on. A worker that dies is not an exception in the task:
the scheduler reschedules the task on another worker, up to its ``allowed-failures``
setting (3 by default; ``client.submit``'s ``retries`` only covers exceptions), after
which the task's future holds a ``KilledWorker`` error, which is recorded the same way.
A run whose sweep went away (its client stopped) stops itself at its next checkpoint.

Tasks report progress as Dask events (topic :data:`TOPIC`), which the client turns into
the live view of runs done, running and failed; the summary is written to
``OUT/sweep.json``.

With a results folder (:mod:`apl.results`, ``apl sweep --results results``) the grid
accumulates across sessions: a cell already in the results folder with the same config
is not submitted at all (:func:`split_results`), and each run is added to the folder by
the client as soon as its task ends done (``on_record`` of :func:`run_sweep`), so a sweep
stopped half-way keeps every cell it finished.
"""

from __future__ import annotations

import json
import re
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from dask.base import tokenize
from distributed import Client, Future, get_worker

from apl.config import APPROACHES, LearnConfig
from apl.io import FOLDER_NAME_RULE, atomic_write_json, is_folder_name
from apl.loop import config_changes, open_run
from apl.owned import FolderError, check
from apl.registry import Registry
from apl.results import ResultsError, add, cell_path, check_folder, check_same
from apl.rundir import RunDir
from apl.runlock import RUN, check_free

TOPIC = "apl-sweep"


class SweepError(ValueError):
    """A sweep that cannot be run as asked; the message says how to fix it."""


class RunCancelled(Exception):
    """A run stopped at a checkpoint because its task was cancelled (see ``_notifier``)."""


def check_name(kind: str, name: str) -> str:
    """Refuse a name that could leave its folder (separators, '..', a leading dot)."""
    if not is_folder_name(name):
        raise SweepError(f"{kind} name {name!r} cannot name a folder: {FOLDER_NAME_RULE}")
    return name


def parse_list(kind: str, text: str) -> list[str]:
    """A comma-separated list of names, each checked, none repeated."""
    names = [check_name(kind, part.strip()) for part in text.split(",") if part.strip()]
    if not names:
        raise SweepError(f"give at least one {kind}")
    if len(set(names)) != len(names):
        raise SweepError(f"{kind}s repeat a name: {text}")
    return names


def parse_seeds(text: str) -> list[int]:
    """Seeds as ``0-9``, ``3`` or ``0,2,5-7`` (ranges inclusive), none repeated."""
    seeds: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        match = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
        if match is None:
            raise SweepError(f"seeds {text!r}: {part!r} is not N or N-M with N, M >= 0")
        low = int(match.group(1))
        high = int(match.group(2) or low)
        if high < low:
            raise SweepError(f"seeds {text!r}: range {part!r} runs backwards")
        seeds.extend(range(low, high + 1))
    if len(set(seeds)) != len(seeds):
        raise SweepError(f"seeds {text!r} repeat a seed")
    return seeds


@dataclass(frozen=True)
class Cell:
    """One run of the grid: its config and its directory (absolute)."""

    config: LearnConfig
    run_dir: Path

    @property
    def name(self) -> str:
        c = self.config
        return f"{c.domain}/{c.approach}/seed{c.seed}"

    @property
    def key(self) -> str:
        """The Dask key: readable, and unique to this config in this directory."""
        return f"apl-run:{self.name}:{tokenize(self.config.to_json(), str(self.run_dir))}"


def expand(
    domains: Sequence[str],
    approaches: Sequence[str],
    seeds: Sequence[int],
    base: Mapping[str, Any],
    out: Path,
) -> list[Cell]:
    """The grid's cells, every config validated, before any work starts.

    A directory that already holds a run with another config is refused: resuming it
    would silently mix two experiments.
    """
    cells = []
    for domain in domains:
        for approach in approaches:
            check_name("domain", domain)
            if approach not in APPROACHES:
                raise SweepError(
                    f"unknown approach {approach!r}; choose one of {', '.join(APPROACHES)}"
                )
            for seed in seeds:
                config = LearnConfig.from_mapping(
                    {**base, "domain": domain, "approach": approach, "seed": seed}
                )
                cell = Cell(config, out.resolve() / domain / approach / f"seed{seed}")
                _check_existing(cell)
                cells.append(cell)
    return cells


def _check_existing(cell: Cell) -> None:
    """Refuse a cell whose folder apl may not write (not a run folder of its own, or one
    another process owns now: a second sweep of a running cell) or that holds a run with
    another config; reads only."""
    try:
        check(cell.run_dir, RUN)
    except FolderError as err:
        raise SweepError(str(err)) from None
    check_free(cell.run_dir)
    if not RunDir(cell.run_dir).config.exists():
        return
    changes = config_changes(cell.run_dir, cell.config)
    if changes:
        raise SweepError(
            f"{cell.run_dir} holds a run with another config ({', '.join(changes)}); "
            "sweep into another --out or remove that run"
        )


def check_plugins(cells: Sequence[Cell], registry: Registry) -> None:
    """Load every domain, classifier and planner the cells name, and build each planner
    with its options, so that a typo fails now, not in every cell."""
    for group, names in (
        ("domains", {c.config.domain for c in cells}),
        ("classifiers", {c.config.classifier for c in cells}),
    ):
        for name in sorted(names):
            registry.load(group, name)
    built: set[str] = set()
    for cell in cells:
        config = cell.config
        spec = json.dumps([config.planner, dict(config.planner_options)], sort_keys=True)
        if spec not in built:
            registry.create("planners", config.planner, **config.planner_options)
            built.add(spec)


# -- in the worker -----------------------------------------------------------------------


def run_cell(config: Mapping[str, Any], run_dir: str, plugin_dirs: Sequence[str]) -> dict[str, Any]:
    """Run one cell to its end in this process; never raises for a failing run.

    Returns ``{"status": "done", "action": "started" | "resumed" | "skipped", "final":
    last metrics line}`` or ``{"status": "failed", "error": ..., "traceback": ...}``.
    """
    torch.set_num_threads(1)  # runs scale out across workers, not across threads
    path = Path(run_dir)
    notify = _notifier(run_dir)
    try:
        action = _run(LearnConfig.from_mapping(config), path, plugin_dirs, notify)
    except Exception as err:  # a failing run is a record, so the other runs go on
        return {
            "status": "failed",
            "error": f"{type(err).__name__}: {err}",
            "traceback": traceback.format_exc(),
        }
    return {"status": "done", "action": action, "final": last_metrics(path)}


def _run(
    config: LearnConfig,
    path: Path,
    plugin_dirs: Sequence[str],
    notify: Callable[[dict[str, Any]], None],
) -> str:
    done = RunDir(path).done()
    if done:
        return "skipped"
    notify({"episode": 0, "transitions": 0})  # running from now: building and training
    # a stopped attempt resumes as its config.json says (_check_existing made sure that
    # is this cell's config, so the code it names is the sweep's own); one without a
    # checkpoint starts again
    registry = Registry.discover(plugin_dirs)
    with open_run(path, registry, config if done is None else None, trust=True) as run:
        notify(run.summary())
        run.explore(on_progress=notify)
    return "started" if done is None else "resumed"


def _notifier(run_dir: str) -> Callable[[dict[str, Any]], None]:
    """Send a run's progress to the client as a Dask event; silent outside a worker.

    It also stops a run nobody waits for any more. Dask cannot interrupt a running task:
    when the sweep's client goes away (Ctrl-C, a lost connection) the worker only marks
    the task cancelled and runs it on. Left alone, it would write the run directory while
    the next ``apl sweep`` resumes the same run elsewhere; so after each episode, its
    checkpoint written, a cancelled task raises :class:`RunCancelled`.
    """
    try:
        worker = get_worker()
    except ValueError:
        return lambda _summary: None
    key = worker.get_current_task()

    def notify(summary: dict[str, Any]) -> None:
        task = worker.state.tasks.get(key)
        if task is None or task.state == "cancelled":
            raise RunCancelled(f"{run_dir}: the sweep waiting for it stopped")
        worker.log_event(
            TOPIC,
            {
                "run": run_dir,
                "worker": worker.address,
                "episode": summary["episode"],
                "transitions": summary["transitions"],
            },
        )

    return notify


def last_metrics(run_dir: Path) -> dict[str, Any] | None:
    lines = RunDir(run_dir).read_metrics()
    return lines[-1] if lines else None


# -- in the client -----------------------------------------------------------------------


@dataclass
class Status:
    """What the live view shows."""

    total: int
    done: int = 0
    failed: int = 0
    running: int = 0
    #: transitions taken so far by the running runs, from their progress events
    transitions: int = 0
    elapsed_s: float = 0.0

    @property
    def waiting(self) -> int:
        return self.total - self.done - self.failed - self.running

    def line(self) -> str:
        return (
            f"runs: {self.done}/{self.total} done, {self.running} running "
            f"({self.transitions} transitions), {self.failed} failed, {self.waiting} waiting "
            f"[{self.elapsed_s:.0f} s]"
        )


def run_sweep(
    client: Client,
    cells: Sequence[Cell],
    plugin_dirs: Sequence[str] = (),
    on_status: Callable[[Status], None] | None = None,
    refresh_s: float = 0.5,
    on_record: Callable[[Cell, dict[str, Any]], dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """Submit every cell, follow them to the end, and return one record per cell, in order.

    ``on_status`` is called every ``refresh_s`` seconds with the counts. A run counts as
    running from its first progress event until its task ends, while the worker that
    sent the event is alive; a run whose worker died waits until another picks it up.
    ``on_record`` is called in the client with each cell's record as its task ends (not
    at the sweep's end, so that what it keeps survives a sweep stopped later); the fields
    it returns are added to the record.
    """
    start = time.perf_counter()
    status = Status(len(cells))
    keys = {str(c.run_dir): c.key for c in cells}
    events: dict[str, dict[str, Any]] = {}  # run dir -> latest progress event

    def on_event(event: tuple[float, dict[str, Any]]) -> None:
        message = event[1]
        if message.get("run") in keys:  # another sweep on the same scheduler is not ours
            events[message["run"]] = message

    client.subscribe_topic(TOPIC, on_event)
    futures = [
        client.submit(
            run_cell, c.config.to_json(), str(c.run_dir), list(plugin_dirs), key=c.key, pure=False
        )
        for c in cells
    ]
    records: dict[str, dict[str, Any]] = {}
    try:
        while True:
            for cell, future in zip(cells, futures, strict=True):
                if cell.key not in records and future.done():
                    record = _record(future)
                    if on_record is not None:
                        record = {**record, **on_record(cell, record)}
                    records[cell.key] = record
            alive = set(client.nthreads())
            latest = dict(events)  # the handler adds to ``events`` from the client's thread
            running = [m for d, m in latest.items() if keys[d] not in records]
            running = [m for m in running if m["worker"] in alive]
            status.failed = sum(r["status"] == "failed" for r in records.values())
            status.done = len(records) - status.failed
            status.running = len(running)
            status.transitions = sum(m["transitions"] for m in running)
            status.elapsed_s = time.perf_counter() - start
            if on_status is not None:
                on_status(status)
            if len(records) == len(futures):
                break
            time.sleep(refresh_s)
    finally:
        client.unsubscribe_topic(TOPIC)
    return [{**cell_fields(c), **records[c.key]} for c in cells]


def _record(future: Future) -> dict[str, Any]:
    """The task's own record, or a failed record for a task that ended without one."""
    if future.status == "finished":
        record: dict[str, Any] = future.result()
        return record
    if future.status == "error":
        err = future.exception()
        tb = "".join(traceback.format_tb(future.traceback()))
        return {"status": "failed", "error": f"{type(err).__name__}: {err}", "traceback": tb}
    return {"status": "failed", "error": f"the task ended as {future.status!r}"}


def cell_fields(cell: Cell) -> dict[str, Any]:
    c = cell.config
    return {"domain": c.domain, "approach": c.approach, "seed": c.seed, "run": cell.name}


def split_results(cells: Sequence[Cell], results: Path) -> tuple[list[Cell], list[Cell]]:
    """(cells to run, cells whose results are already in ``results``).

    A cell is in the results folder when its folder there holds a run of the same config;
    one with another config is refused (:func:`apl.results.check_same`), as ``expand``
    refuses a run directory with another config; so is a ``results`` folder that is not
    apl's own (:func:`apl.results.check_folder`).
    """
    try:
        check_folder(results)
    except ResultsError as err:
        raise SweepError(str(err)) from None
    todo: list[Cell] = []
    there: list[Cell] = []
    for cell in cells:
        try:
            same = check_same(cell_path(results, cell.config), cell.config)
        except ResultsError as err:
            raise SweepError(str(err)) from None
        (there if same else todo).append(cell)
    return todo, there


def results_record(cell: Cell, results: Path) -> dict[str, Any]:
    """The record of a cell skipped because its results are in ``results``."""
    path = cell_path(results, cell.config)
    return {
        **cell_fields(cell),
        "status": "done",
        "action": "in results",
        "results": str(path),
        "final": last_metrics(path),
    }


def add_to_results(results: Path) -> Callable[[Cell, dict[str, Any]], dict[str, Any]]:
    """An ``on_record`` for :func:`run_sweep`: each done run goes into ``results``.

    A run that cannot be added (its cell appeared there meanwhile, from another sweep)
    keeps its record done, with the reason under ``results_error``: the run itself is
    fine and stays in OUT, from where ``apl results add`` can take it.
    """

    def on_record(cell: Cell, record: dict[str, Any]) -> dict[str, Any]:
        if record["status"] != "done":
            return {}
        try:
            return {"results": str(add(cell.run_dir, results))}
        except (ResultsError, OSError) as err:
            return {"results_error": str(err)}

    return on_record


def write_summary(out: Path, records: Sequence[dict[str, Any]], wall_s: float) -> Path:
    """``OUT/sweep.json``: counts, wall time, and each cell's status and final metrics."""
    counts = {s: sum(r["status"] == s for r in records) for s in ("done", "failed")}
    path = out / "sweep.json"
    atomic_write_json(path, {"counts": counts, "wall_s": round(wall_s, 1), "cells": records})
    return path
