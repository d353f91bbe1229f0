"""The results folder: finished runs' small files, one folder per grid cell, kept in git.

Run directories (``runs/...``) do not outlive a session and hold megabytes of checkpoint;
the study has to accumulate run by run across sessions. So a finished run's few files
that ``apl report`` reads are copied into ``RESULTS/<domain>/<cell>/seed<k>/``::

    config.json      the run's LearnConfig, as the run wrote it
    metrics.jsonl    one line per evaluation, as the run wrote it
    learned/domain.pddl   the final learned operators (Table 1 reads its predicates)
    snapshots/*.npz  Covers snapshots, only for ``main`` runs in the paper's setup (the
                     Covers figure reads no others), compacted: see :func:`compact_snapshot`
    summary.json     wall time, transitions, final solved, query cost, build commit (from
                     the run's build.json, :mod:`apl.provenance`: its latest resume's, and
                     under ``builds`` every build that ran part of it)

and nothing else (no checkpoint, no log, no learned problems). ``<cell>`` is the
approach, with the departures from the paper's setup appended (``main-mlp`` for the
single-MLP ablation; see :func:`cell_name`), so each line of a figure is one folder.

A cell is written into a hidden temporary folder beside its place and renamed into it,
so a killed ``apl results add`` leaves either the whole cell or none of it. The rename, and
the check before it that the cell is not there yet, happen under a lock on the results
folder (:func:`apl.runlock.held`), so of two adds of one cell at once one is refused.

The results folder is apl's own (:mod:`apl.owned`): a new or empty folder is marked as a
results folder before the first cell is written, and one an earlier build made is known by
its cells (``*/*/seed*/summary.json``); any other folder is refused, and so is a cell to be
replaced that holds files a cell does not, or a link on a cell's path.
"""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import tempfile
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from apl import provenance, runfiles
from apl.checkpoint import CheckpointError, read_progress
from apl.config import LearnConfig
from apl.io import atomic_write_json
from apl.loop import (
    check_config_digest,
    config_changes,
    counted_metrics,
    read_config,
    read_learned_domain,
)
from apl.owned import FolderError, Kind, check, claim, refuse_links
from apl.registry import Registry
from apl.rundir import RunDir
from apl.runlock import held
from apl.snapshots import read_snapshot

#: the files of a finished run that a results cell keeps (snapshots and summary aside)
_LAYOUT = RunDir(Path())
KEPT = tuple(str(p) for p in (_LAYOUT.config, _LAYOUT.metrics, _LAYOUT.learned_domain))
_LOG_TIME = re.compile(r"^(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d{3}) ")
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+")


class ResultsError(ValueError):
    """A run that cannot go into the results folder; the message is one line saying why."""


def cell_name(config: LearnConfig) -> str:
    """The cell folder of a run: its approach, then each departure from the paper's setup.

    The departures are :meth:`LearnConfig.departures`, as in
    :func:`apl.report.runs.condition`: ``main``, ``main-mlp``,
    ``main-label-noise-0.05``, ``main-explore-hybrid``,
    ``main-query-bald-label-noise-0.1``. Runs differing in anything else (budget, tasks)
    share a cell name, and the results folder holds one of them per seed (see
    :func:`check_same`).
    """
    parts = [config.approach]
    for setting, value in config.departures():
        if setting in ("explorer", "query policy"):
            parts.append(f"{_CELL_PREFIX[setting]}-{_safe(value)}")
        elif setting == "classifier":
            parts.append(_safe(value))
        else:
            parts.append(f"{setting.replace(' ', '-')}-{value}")
    return "-".join(parts)


#: how a cell name marks a plugin other than the approach's
_CELL_PREFIX = {"explorer": "explore", "query policy": "query"}


def _safe(name: str) -> str:
    """A plugin name as a folder-name part (``sklearn:x.Y`` -> ``sklearn_x.Y``)."""
    return _UNSAFE.sub("_", name).strip("_.") or "plugin"


def _check_domain_options(cell: Path, config: LearnConfig) -> None:
    """Refuse a run whose domain options differ from those of the other seeds of its
    cell: a cell's name does not carry them (the study's cells share their domain's), so
    a seed made on another version of the domain would mix two domains in one line."""
    for seed in sorted(cell.parent.glob("seed*")):
        if seed == cell or not RunDir(seed).config.is_file():
            continue
        theirs = read_config(seed).domain_options
        if dict(theirs) != dict(config.domain_options):
            raise ResultsError(
                f"{seed} was made with domain options {dict(theirs)}, this run with "
                f"{dict(config.domain_options)}; give the run the cell's domain options, or "
                "remake the cell's other seeds"
            )


def cell_path(results: Path, config: LearnConfig) -> Path:
    """``RESULTS/<domain>/<cell>/seed<k>``."""
    return results / config.domain / cell_name(config) / f"seed{config.seed}"


def missing(run_dir: Path) -> list[str]:
    """What a finished run has and ``run_dir`` lacks; empty when the run is finished.
    A file there but damaged is a :class:`~apl.runfiles.RunFileError` naming it."""
    if not run_dir.is_dir():
        return [f"the folder {run_dir}"]
    runfiles.check_folder(run_dir)
    lacking = [name for name in KEPT if not (run_dir / name).is_file()]
    files = RunDir(run_dir)
    metrics = files.metrics
    if metrics.is_file() and not runfiles.read_bytes(metrics).strip():
        lacking.append(f"an evaluation in {metrics}")
    checkpoint = files.checkpoint
    if not checkpoint.is_file():
        lacking.append(checkpoint.name)
    elif not RunDir(run_dir).done():
        lacking.append(f"its end ({checkpoint.name} says done: false; resume it)")
    return lacking


@dataclass(frozen=True)
class FinishedRun:
    """A finished run's files as a results cell keeps them, each read and checked."""

    config: LearnConfig
    #: KEPT's relative paths -> their bytes (metrics.jsonl: the lines the checkpoint counts)
    files: dict[str, bytes]
    metrics: list[dict[str, Any]]
    #: snapshots/NAME -> the compacted snapshot (main runs only)
    snapshots: dict[str, bytes]


def read_finished(run_dir: Path, registry: Registry | None = None) -> FinishedRun:
    """The finished run in ``run_dir``, checked as ``apl learn --resume`` checks it: its
    config.json is the one its checkpoint was made with (both checksums required), the
    checkpoint says done, metrics.jsonl holds the lines it counts, each a metrics record,
    learned/domain.pddl reads as a PDDL domain of the run's domain (where ``registry``, by
    default the installed plugins', has that domain), and no file is a link (a link's
    target is never copied into the results folder). Reads only."""
    lacking = missing(run_dir)
    if lacking:
        raise ResultsError(f"{run_dir} is not a finished run: it lacks {', '.join(lacking)}")
    config = read_config(run_dir)
    layout = RunDir(run_dir)
    try:
        progress, digest = read_progress(layout.checkpoint)
    except CheckpointError as err:
        raise ResultsError(str(err)) from None
    check_config_digest(run_dir, config, digest)
    lines = counted_metrics(run_dir, progress.metrics_lines)
    if not lines:
        raise ResultsError(f"{layout.metrics}: no evaluation counted by {layout.checkpoint}")
    metrics = [json.loads(line) for line in lines]
    domain_text = read_learned_domain(run_dir, config, registry or Registry.discover())
    files = {
        str(_LAYOUT.config): runfiles.read_bytes(layout.config),
        str(_LAYOUT.metrics): "".join(lines).encode(),
        str(_LAYOUT.learned_domain): domain_text,
    }
    snapshots = {}
    if cell_name(config) == "main":  # the Covers figure reads main's snapshots only
        snapshots = {snap.name: compact_snapshot(snap) for snap in layout.snapshot_files()}
    return FinishedRun(config, files, metrics, snapshots)


def check_same(cell: Path, config: LearnConfig) -> bool:
    """Whether ``cell`` holds a run of ``config``: False when absent, an error when other.

    A results cell with another config (another budget, say) is not silently kept or
    replaced: it would mix two experiments in one line of the figures.
    """
    if not RunDir(cell).config.is_file():
        return False
    changes = config_changes(cell, config)
    if changes:
        raise ResultsError(
            f"{cell} holds a run with another config ({', '.join(changes)}); remove that cell "
            "(git rm -r) or use its config"
        )
    return True


def add(
    run_dir: Path, results: Path, replace: bool = False, registry: Registry | None = None
) -> Path:
    """Copy the finished run in ``run_dir`` into its cell of ``results``; returns the cell.

    Refuses an unfinished or damaged run (naming what it lacks, or the file and what is
    wrong: :func:`read_finished`) and a cell already there, unless ``replace``. What is
    written is what was read and checked, never a file read again.
    """
    run = read_finished(run_dir, registry)
    config = run.config
    cell = cell_path(results, config)
    if cell.exists() and not replace:
        raise ResultsError(f"{cell} already holds this cell; pass --replace to overwrite it")
    _check_domain_options(cell, config)
    made = summary(run_dir, config, run.metrics)
    _claim(results, cell)
    cell.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(dir=cell.parent, prefix=f".{cell.name}.", suffix=".tmp"))
    try:
        for name, data in run.files.items():
            (staging / name).parent.mkdir(parents=True, exist_ok=True)
            (staging / name).write_bytes(data)
        if run.snapshots:
            kept = RunDir(staging).snapshots
            kept.mkdir()
            for name, data in run.snapshots.items():
                (kept / name).write_bytes(data)
        atomic_write_json(staging / "summary.json", made)
        _put(staging, cell, results, replace)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    return cell


def _legacy_results(folder: Path) -> bool:
    """A results folder made before the marker: it holds a cell apl wrote."""
    return any(p.is_file() for p in folder.glob("*/*/seed*/summary.json"))


#: a results folder, the ``--results`` of ``apl results add`` and ``apl sweep``
RESULTS = Kind("results", "--results", _legacy_results)
#: what a results cell holds, each a path relative to the cell (snapshots aside)
_CELL_FILES = frozenset((*KEPT, "summary.json"))


def check_folder(results: Path) -> None:
    """Refuse ``results`` unless it is new, empty or a results folder apl wrote; reads only."""
    try:
        check(results, RESULTS)
    except FolderError as err:
        raise ResultsError(str(err)) from None


def _claim(results: Path, cell: Path) -> None:
    """Make ``results`` a results folder apl may write ``cell`` into (marking it if new),
    with no link on the cell's path: writing would follow it out of the folder."""
    try:
        claim(results, RESULTS)
        refuse_links(results, [results / cell.relative_to(results).parts[0]])
    except FolderError as err:
        raise ResultsError(str(err)) from None


def _put(staging: Path, cell: Path, results: Path, replace: bool) -> None:
    """Rename the written ``staging`` folder to ``cell``, under the results folder's lock:
    the cell another ``apl results add`` put there meanwhile is refused unless ``replace``,
    and a cell to be replaced that holds other files than a cell's is refused."""
    with held(results):
        if cell.exists() and not replace:
            raise ResultsError(f"{cell} already holds this cell; pass --replace to overwrite it")
        if cell.exists():
            foreign = sorted(
                str(p.relative_to(cell)) for p in cell.rglob("*")
                if not p.is_dir() and str(p.relative_to(cell)) not in _CELL_FILES
                and not (p.parent.name == "snapshots" and p.suffix == ".npz")
            )  # fmt: skip
            if foreign or not cell.is_dir():
                raise ResultsError(
                    f"{cell} holds files that a results cell does not ({', '.join(foreign[:3])}"
                    "); move them out of the results folder, then add the run again"
                )
            shutil.rmtree(cell)
        os.replace(staging, cell)


def compact_snapshot(path: Path) -> bytes:
    """A snapshot with what the Covers figure reads, a third of its size.

    The classifier's mean is kept as float16 (a figure and a 4-decimal CSV need no more)
    and its entropy dropped: it is the binary entropy of the mean, which
    :mod:`apl.report.covers` computes when the file lacks it. About 6 kB instead of 20.
    """
    arrays: dict[str, Any] = {k: v for k, v in read_snapshot(path).items() if k != "entropy"}
    arrays["mean"] = arrays["mean"].astype(np.float16)
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def summary(
    run_dir: Path, config: LearnConfig, metrics: list[dict[str, Any]] | None = None
) -> dict[str, Any]:
    """The cell's summary.json: what a reader of the results wants without opening metrics.

    ``wall_s`` is the run's elapsed time: the last evaluation's ``elapsed_s`` where the
    loop writes one, else the span of the run's log.txt, else checkpoint.json's time less
    config.json's; ``wall_source`` says which. A resumed run's span includes the time it
    was stopped. ``eval_s`` is the evaluations' time, summed (each line's ``eval_s``, or
    ``wall_s``, the name the loop gives it today). ``metrics`` are the run's checked
    metrics lines (read from its metrics.jsonl when not given). The summary names no path
    of the machine that added it.
    """
    metrics = RunDir(run_dir).read_metrics() if metrics is None else metrics
    final = metrics[-1]
    wall, source = run_wall_s(run_dir, metrics)
    commit, dirty, commit_source = run_build(run_dir)
    recorded = provenance.read(RunDir(run_dir).build) or {}
    return {
        "domain": config.domain,
        "cell": cell_name(config),
        "approach": config.approach,
        "seed": config.seed,
        "episodes": final["episode"],
        "transitions": final["transitions"],
        "evaluations": len(metrics),
        "tasks": final["tasks"],
        "solved": final["solved"],
        "query_cost": final["query_cost"],
        "wall_s": None if wall is None else round(wall, 1),
        "wall_source": source,
        "eval_s": round(sum(eval_seconds(m) for m in metrics), 1),
        "commit": commit,
        "commit_dirty": dirty,
        "commit_source": commit_source,
        #: every build that ran part of it, the start's first (None where a run began
        #: before build.json existed); empty for a run with no build.json
        "builds": provenance.per_part(recorded, "commit") if recorded else [],
        #: the platforms (apl.provenance.platform) of those parts, in the same order; None
        #: for a part run before build.json named its platform
        "platforms": provenance.per_part(recorded, "platform") if recorded else [],
        "added": datetime.now().astimezone().isoformat(timespec="seconds"),
    }


def run_build(run_dir: Path) -> tuple[str | None, bool | None, str]:
    """The build that made the run, and where that comes from: the run's build.json
    (``run``; its latest resume's build where it was resumed), else, for a run older than
    that file, the checkout adding it (``adding checkout``)."""
    recorded = provenance.read(RunDir(run_dir).build)
    if recorded is not None:
        last = (recorded.get("resumed") or [recorded])[-1]
        return last.get("commit"), last.get("dirty"), "run"
    commit, dirty = provenance.build_commit()
    return commit, dirty, "adding checkout"


def eval_seconds(line: dict[str, Any]) -> float:
    """One evaluation's time: ``eval_s`` when the loop writes it, else today's ``wall_s``."""
    value = line.get("eval_s", line.get("wall_s"))
    return float(value) if value is not None else 0.0


def run_wall_s(run_dir: Path, metrics: list[dict[str, Any]]) -> tuple[float | None, str]:
    """The run's elapsed seconds and where they come from (see :func:`summary`)."""
    if metrics and metrics[-1].get("elapsed_s") is not None:
        return float(metrics[-1]["elapsed_s"]), "metrics elapsed_s"
    files = RunDir(run_dir)
    log = files.log
    if runfiles.check_regular(log):
        text = runfiles.read_bytes(log).decode("utf-8", errors="replace")
        times = [m.group(1) for m in map(_LOG_TIME.match, text.splitlines()) if m]
        if len(times) >= 2:
            fmt = "%Y-%m-%d %H:%M:%S,%f"
            span = datetime.strptime(times[-1], fmt) - datetime.strptime(times[0], fmt)
            return span.total_seconds(), "log.txt span"
    start, end = files.config, files.checkpoint
    if start.is_file() and end.is_file():
        return end.stat().st_mtime - start.stat().st_mtime, "file times"
    return None, "unknown"


@dataclass(frozen=True)
class CellSize:
    """The results folder's cells and bytes, for the note that states its size."""

    cells: int
    bytes: int


def size(results: Path) -> CellSize:
    cells = sum(1 for _ in results.rglob("summary.json")) if results.is_dir() else 0
    total = sum(p.stat().st_size for p in results.rglob("*") if p.is_file()) if cells else 0
    return CellSize(cells, total)
