"""Tabulate the side-by-side: per-predicate query shares, query cost and solved counts.

Each ``--arm LABEL=GLOB`` names run folders of one arm: apl's (``metrics.jsonl``, one line
per evaluation) or the authors' through ``predicators_counts.py`` (``cycles.jsonl``, one
line per cycle). A run's share of a predicate is its queried ground atoms of that
predicate over all its queried atoms at the run's end, in percent (as Table 1 of apl's
report counts them); cells give the mean over the arm's seeds with the 95% t half-width,
then the seeds' own values. Solved counts are read at the first evaluation at or after
each ``--at`` transition count, and query costs at the first line at or after it.

    .venv/bin/python bench/side_by_side/compare.py --at 100,200,300 --cost-at 20,100 \\
        --arm "authors=/tmp/sbs/pred-s*" --arm "apl=/tmp/sbs/apl-default/apl-s*"
"""

from __future__ import annotations

import argparse
import glob
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from apl.report.curves import t_interval


@dataclass(frozen=True)
class Run:
    """One seed's rows: (transitions, cumulative per-predicate counts, cost, solved)."""

    name: str
    rows: list[tuple[int, dict[str, int], float, float | None]]

    @property
    def final(self) -> dict[str, int]:
        return self.rows[-1][1]

    def cost_at(self, transitions: int) -> float | None:
        """Query cost at the first line at or after ``transitions``."""
        for t, _, cost, _ in self.rows:
            if t >= transitions:
                return cost
        return None

    def solved_at(self, transitions: int) -> float | None:
        """Solved count at the first evaluation at or after ``transitions``."""
        for t, _, _, solved in self.rows:
            if t >= transitions and solved is not None:
                return solved
        return None


def load(folder: Path) -> Run:
    """Read one run folder of either side."""
    rows = []
    apl_side = (folder / "metrics.jsonl").exists()
    path = folder / ("metrics.jsonl" if apl_side else "cycles.jsonl")
    for line in path.read_text().splitlines():
        r = json.loads(line)
        counts = {k: int(v) for k, v in r["queries_per_predicate"].items()}
        rows.append((int(r["transitions"]), counts, float(r["query_cost"]), r["solved"]))
    return Run(folder.name, rows)


def _read_at(
    runs: list[Run], read: Callable[[Run, int], float | None], transitions: int, digits: int
) -> str:
    """A figure read from every run at ``transitions``, as a cell; "n/a" where a run lacks it."""
    got = [read(r, transitions) for r in runs]
    vals = [float(v) for v in got if v is not None]
    return _mean_cell(vals, digits) if len(vals) == len(got) else "n/a"


def _mean_cell(values: list[float], digits: int = 1) -> str:
    """Mean ± 95% t half-width over seeds, then the seeds' values (one seed: its value)."""
    if len(values) == 1:
        return f"{values[0]:.{digits}f}"
    mean, low, _, _ = t_interval(np.array(values, dtype=float).reshape(-1, 1))
    each = ", ".join(f"{v:.{digits}f}" for v in values)
    return f"{float(mean[0]):.{digits}f} ± {float(mean[0] - low[0]):.{digits}f} ({each})"


def _label(arm: str, seeds: int) -> str:
    return f"{arm} ({seeds} seed{'' if seeds == 1 else 's'})"


def table(arms: dict[str, list[Run]], at: list[int], cost_at: list[int]) -> str:
    """The comparison as a Markdown table, one column per arm."""
    preds = sorted({p for runs in arms.values() for r in runs for p in r.final})
    head = "| | " + " | ".join(_label(a, len(r)) for a, r in arms.items()) + " |"
    lines = [head, "|" + " --- |" * (len(arms) + 1)]
    for p in preds:
        cells = []
        for runs in arms.values():
            shares = [100.0 * r.final.get(p, 0) / max(1, sum(r.final.values())) for r in runs]
            cells.append(_mean_cell(shares))
        lines.append(f"| {p} share (%) | " + " | ".join(cells) + " |")
    cost = [_mean_cell([r.rows[-1][2] for r in runs], 0) for runs in arms.values()]
    lines.append("| query cost | " + " | ".join(cost) + " |")
    for t in cost_at:
        cells = [_read_at(runs, Run.cost_at, t, 0) for runs in arms.values()]
        lines.append(f"| query cost at ≥ {t} transitions | " + " | ".join(cells) + " |")
    ends = [", ".join(str(r.rows[-1][0]) for r in runs) for runs in arms.values()]
    lines.append("| transitions at the end | " + " | ".join(ends) + " |")
    for t in at:
        cells = [_read_at(runs, Run.solved_at, t, 1) for runs in arms.values()]
        lines.append(f"| solved of 50 at ≥ {t} transitions | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    """Parse the arms and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--arm", action="append", required=True, help="LABEL=GLOB")
    parser.add_argument("--at", default="100,200,300", help="transition counts of solved")
    parser.add_argument("--cost-at", default="", help="transition counts of query cost")
    args = parser.parse_args()
    arms: dict[str, list[Run]] = {}
    for spec in args.arm:
        label, _, pattern = spec.partition("=")
        folders = sorted(Path(p) for p in glob.glob(pattern) if Path(p).is_dir())
        arms[label] = [load(f) for f in folders]
    at = [int(t) for t in args.at.split(",") if t]
    cost_at = [int(t) for t in args.cost_at.split(",") if t] or at
    print(table(arms, at, cost_at))


if __name__ == "__main__":
    main()
