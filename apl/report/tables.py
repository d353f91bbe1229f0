"""The paper's Table 1: the share of the main approach's queries that asks about each predicate.

Rows are domains, columns predicates (a dash where a domain has no such predicate).
A cell is the mean over the domain's ``main`` runs of each run's share of queries that
asks about the predicate, with its 95% t-interval over the runs (the seeds), so two
builds' tables can be compared as the paper's are. The CSV also has the pooled share:
the predicate's queries over all runs as a percentage of all their queries, where the
expert's effort went in total. Counts are the final ``queries_per_predicate`` of each
run's last evaluation.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apl.report.curves import t_interval
from apl.report.runs import RunData


@dataclass(frozen=True)
class QueryRow:
    domain: str
    predicate: str
    queries: int
    #: pooled: the predicate's queries over all runs' queries, in percent
    percent: float
    runs: int
    #: the mean over runs of each run's share, in percent, and its 95% t half-width (NaN
    #: for one run)
    mean: float
    half: float


def query_rows(runs: Sequence[RunData], domains: Sequence[str]) -> list[QueryRow]:
    """One row per (domain, predicate of that domain), over the given (main) runs."""
    rows = []
    for domain in domains:
        mine = [r for r in runs if r.domain == domain]
        if not mine:
            continue
        counts: dict[str, int] = dict.fromkeys(mine[0].predicates(), 0)
        for r in mine:
            for pred, n in r.final["queries_per_predicate"].items():
                counts[pred] = counts.get(pred, 0) + int(n)
        total = sum(counts.values())
        shares = np.array([[_share(r, pred) for pred in counts] for r in mine])
        mean, low, _, _ = t_interval(shares)
        for j, (pred, n) in enumerate(counts.items()):
            pooled = 100.0 * n / total if total else 0.0
            rows.append(
                QueryRow(
                    domain, pred, n, pooled, len(mine), float(mean[j]), float(mean[j] - low[j])
                )
            )
    return rows


def _share(run: RunData, predicate: str) -> float:
    """The percentage of ``run``'s queries that asked about ``predicate`` (NaN: none asked)."""
    counts = run.final["queries_per_predicate"]
    total = sum(int(n) for n in counts.values())
    return 100.0 * int(counts.get(predicate, 0)) / total if total else float("nan")


def write_csv(path: Path, rows: Sequence[QueryRow]) -> None:
    with path.open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(["domain", "predicate", "queries", "percent", "runs", "mean", "ci95"])
        for r in rows:
            out.writerow(
                [r.domain, r.predicate, r.queries, f"{r.percent:.2f}", r.runs,
                 f"{r.mean:.2f}", f"{r.half:.2f}"]
            )  # fmt: skip


def _cell(row: QueryRow) -> str:
    """``mean% ± half`` (the 95% interval over runs), or ``mean%`` for a single run."""
    if math.isnan(row.half):
        return f"{row.mean:.1f}%"
    return f"{row.mean:.1f}% ± {row.half:.1f}"


def markdown(rows: Sequence[QueryRow]) -> str:
    """Table 1's layout: a row per domain, a column per predicate, cells in percent (the
    mean over runs, ± the 95% t-interval's half-width)."""
    domains = list(dict.fromkeys(r.domain for r in rows))
    predicates = list(dict.fromkeys(r.predicate for r in rows))
    cell = {(r.domain, r.predicate): _cell(r) for r in rows}
    runs = {r.domain: r.runs for r in rows}
    lines = [
        "| domain (runs) | " + " | ".join(predicates) + " |",
        "|---|" + "---:|" * len(predicates),
    ]
    for d in domains:
        cells = [cell.get((d, p), "–") for p in predicates]
        lines.append(f"| {d} ({runs[d]}) | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
