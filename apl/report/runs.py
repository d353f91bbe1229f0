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

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from apl.config import APPROACHES, LearnConfig
from apl.loop import read_config
from apl.rundir import RunDir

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
        text = path.read_text() if path.exists() else ""
        block = text.partition("(:predicates")[2].partition("\n  )")[0]
        found = [m.group(1) for m in map(_PREDICATE_LINE.match, block.splitlines()) if m]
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
            if metrics.is_file() and RunDir(metrics.parent).config.is_file():
                found.add(metrics.parent.resolve())
    return sorted(found)


def load_run(path: Path) -> RunData | None:
    """The run in ``path``; None when it has no evaluation yet."""
    metrics = tuple(RunDir(path).read_metrics())
    if not metrics:
        return None
    return RunData(path, read_config(path), metrics)


def load_runs(paths: Sequence[Path]) -> list[RunData]:
    runs = [load_run(p) for p in find_runs(paths)]
    return [r for r in runs if r is not None]
