"""Finding run directories and reading them into what the figures group by.

A run directory is any folder with ``config.json`` and ``metrics.jsonl`` (see
:mod:`apl.loop`); a sweep folder is any folder above run directories. A run belongs to a
*condition*: its approach, plus a note for each of the three settings the paper varies
away from its defaults (the classifier, label noise and transition noise), so that
``main``, ``main (mlp)`` and ``main (label noise 0.05)`` are separate lines while seeds of
one condition are averaged. Other settings (budget, evaluation tasks, ...) are not part
of the condition: runs that differ only in those are averaged together.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apl.config import APPROACHES, LearnConfig
from apl.loop import Vocabulary, check_metrics_count, domain_vocabulary, read_checked
from apl.registry import Registry
from apl.rundir import RunDir
from apl.runfiles import RunFileError, check_folder, check_regular, read_text
from apl.snapshots import read_snapshot

_PREDICATE_LINE = re.compile(r"^\s*\(([A-Za-z][A-Za-z0-9_]*)[\s)]")


@dataclass(frozen=True)
class RunData:
    """One run: where it is, its config, and its evaluations in order."""

    path: Path
    config: LearnConfig
    metrics: tuple[dict[str, Any], ...]

    @property
    def domain(self) -> str:
        return self.config.domain

    @property
    def condition(self) -> str:
        return condition(self.config)

    @property
    def final(self) -> dict[str, Any]:
        return self.metrics[-1]

    def series(self, key: str) -> tuple[np.ndarray, np.ndarray]:
        """(transitions, values of ``key``) at each evaluation; for ``query_cost``, after
        every episode, where the run logged the episodes between evaluations."""
        points: list[tuple[float, float]] = []
        for m in self.metrics:
            if key == "query_cost":
                points += [(t, cost) for t, cost in m.get("query_cost_between", [])]
            points.append((m["transitions"], m[key]))
        x, y = np.array(points, dtype=np.float64).reshape(-1, 2).T
        return x, y

    def predicates(self) -> list[str]:
        """The domain's predicates, from the learned PDDL domain the run wrote."""
        path = RunDir(self.path).learned_domain
        found = declared_predicates(read_text(path)) if check_regular(path) else []
        return found or sorted(self.final["queries_per_predicate"])


def condition(config: LearnConfig) -> str:
    """The line a run is drawn on: its approach and how it departs from the paper's setup."""
    notes = [
        f"{value} {_CONDITION_SUFFIX[setting]}"
        if setting in _CONDITION_SUFFIX
        else value
        if setting == "classifier"
        else f"{setting} {value}"
        for setting, value in config.departures()
    ]
    return f"{config.approach} ({', '.join(notes)})" if notes else config.approach


#: how a report line names a plugin other than the approach's
_CONDITION_SUFFIX = {"explorer": "explorer", "query policy": "queries"}


def condition_order(name: str) -> tuple[int, str]:
    """Sort conditions as the paper lists approaches, variants after their approach."""
    approach = name.split(" (")[0]
    names = list(APPROACHES)
    return (names.index(approach) if approach in names else len(names), name)


def find_runs(paths: Iterable[Path]) -> list[Path]:
    """Every run directory at or under ``paths``, each once, in path order."""
    found: set[Path] = set()
    for root in paths:
        if not root.exists():
            raise FileNotFoundError(f"{root} does not exist")
        name = RunDir(root).metrics.name
        for metrics in [root / name, *root.rglob(name)]:
            config = RunDir(metrics.parent).config
            if os.path.lexists(metrics) and os.path.lexists(config):
                check_folder(metrics.parent)  # a folder or link in place of a run's file
                found.add(metrics.parent.resolve())
    return sorted(found)


def load_run(
    path: Path, registry: Registry | None = None, vocabularies: dict[str, Vocabulary] | None = None
) -> RunData | None:
    """The run in ``path``; None when it has no evaluation yet. Every file of it that the
    report reads is checked first (:mod:`apl.runfiles`; the checkpoint's checksums and
    config digest, the predicates learned/domain.pddl declares as the domain's, where
    ``registry`` has the domain, and each snapshot), so a damaged one is refused in one
    line before anything is written."""
    config, progress = read_checked(path)
    files = RunDir(path)
    metrics = tuple(files.read_metrics())
    if progress is not None:
        check_metrics_count(files.metrics, len(metrics), progress.metrics_lines)
    if not metrics:
        return None
    if files.learned_domain.exists() or files.learned_domain.is_symlink():
        _check_predicates(files.learned_domain, config, registry, vocabularies)
    for snapshot in files.snapshot_files():
        read_snapshot(snapshot)
    return RunData(path, config, metrics)


def declared_predicates(text: str) -> list[str]:
    """The predicate names a PDDL domain's ``(:predicates ...)`` block declares."""
    block = text.partition("(:predicates")[2].partition("\n  )")[0]
    return [m.group(1) for m in map(_PREDICATE_LINE.match, block.splitlines()) if m]


def _check_predicates(
    path: Path,
    config: LearnConfig,
    registry: Registry | None,
    vocabularies: dict[str, Vocabulary] | None,
) -> None:
    """Refuse a learned domain.pddl that is not UTF-8 text declaring predicates of the
    run's domain (where ``registry`` has it): what the report reads of it."""
    found = declared_predicates(read_text(path))
    if not found:
        raise RunFileError(f"{path}: declares no predicates (no (:predicates ...) block)")
    vocabulary = domain_vocabulary(registry or Registry.discover(), config.domain, vocabularies)
    if vocabulary is not None:
        known = [p.name for p in vocabulary[1]]
        unknown = [name for name in found if name not in known]
        if unknown:
            raise RunFileError(
                f"{path}: predicate {unknown[0]} is not one of {config.domain}'s "
                f"({', '.join(known)})"
            )


def load_runs(paths: Sequence[Path]) -> list[RunData]:
    registry = Registry.discover()
    vocabularies: dict[str, Vocabulary] = {}
    runs = [load_run(p, registry, vocabularies) for p in find_runs(paths)]
    return [r for r in runs if r is not None]
