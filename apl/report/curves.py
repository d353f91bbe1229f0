"""Mean curves over seeds with 95% t-confidence bands, on a common transitions grid.

Seeds of one condition are evaluated at different transition counts (an episode ends
early when the explorer has no action, and ``eval_every`` may differ), so their curves
are aligned before averaging. Each run's metric is a step function of transitions: at
``x`` it is the value of the run's last evaluation at or before ``x`` (what the agent
would have scored had it been evaluated then, since its models change only when it is
retrained, after an episode). The common grid is the union of every run's evaluation
points, so no evaluation is lost and nothing is interpolated between two evaluations.
Past a run's last evaluation the run has no value: the mean at ``x`` is over the runs
that reached ``x``, and ``n`` in the CSV says how many those are.

Where several evaluations share a transition count (No Actions takes no transition, so
all its evaluations are at 0), the step function takes the last of them: No Actions is
one point, its final score, as in the paper's figure.

The band is mean ± t(0.975, n - 1) · s / √n, with s the sample standard deviation over
seeds; with one run there is no band (NaN in the CSV). The t quantile comes from SciPy,
which scikit-learn, a dependency of apl, requires. With few seeds the band reaches past
what the metric can be (below 0 solved, above the number of tasks), so it is clipped to
the metric's range (:func:`curve`'s ``upper``; every metric is a count, so >= 0), in the
CSV as in the figures: a band is a statement about where the mean can be.

A curve also knows its condition's number of runs (``seeds``), each run's values (for
figures that draw every seed) and how far all of them reach (``full_until``): the
figures draw each line only where every one of its seeds counts, so the seed count in
the legend holds along the whole line.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import stats

from apl.report.runs import RunData


@dataclass(frozen=True)
class Curve:
    """One condition's mean curve of one metric in one domain."""

    domain: str
    condition: str
    metric: str
    x: np.ndarray
    mean: np.ndarray
    low: np.ndarray
    high: np.ndarray
    n: np.ndarray
    #: the condition's runs (seeds) in this domain
    seeds: int
    #: each run's step values on ``x`` (a row per run, NaN past the run's end)
    values: np.ndarray

    @property
    def full_until(self) -> float:
        """The last transitions count at which every one of the seeds has a value."""
        full = self.x[self.n == self.seeds]
        return float(full[-1]) if len(full) else float(self.x[0])

    @property
    def single_point(self) -> bool:
        """One evaluation point (No Actions: every evaluation at 0 transitions)."""
        return len(self.x) == 1

    def at(self, x: float) -> int:
        """The index of the last grid point at or before ``x`` (0 if none)."""
        return max(int(np.searchsorted(self.x, x, side="right")) - 1, 0)


def step_values(x: np.ndarray, y: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The step function through (x, y), read at ``grid``; NaN before x[0] or after x[-1]."""
    index = np.searchsorted(x, grid, side="right") - 1
    out = y[np.clip(index, 0, len(y) - 1)].astype(np.float64)
    out[(index < 0) | (grid > x[-1])] = np.nan
    return out


def t_interval(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Column-wise mean, 95% t-band (low, high) and count over the non-NaN rows."""
    n = np.sum(~np.isnan(values), axis=0)
    mean = np.full(values.shape[1], np.nan)
    half = np.full(values.shape[1], np.nan)
    some, several = n >= 1, n >= 2
    mean[some] = np.nanmean(values[:, some], axis=0)
    sd = np.nanstd(values[:, several], axis=0, ddof=1)
    half[several] = stats.t.ppf(0.975, n[several] - 1) * sd / np.sqrt(n[several])
    return mean, mean - half, mean + half, n


def run_values(runs: Sequence[RunData], metric: str) -> tuple[np.ndarray, np.ndarray]:
    """(the common grid, one row of step values per run, NaN past a run's end)."""
    series = [r.series(metric) for r in runs]
    grid = np.unique(np.concatenate([x for x, _ in series]))
    return grid, np.stack([step_values(x, y, grid) for x, y in series])


def curve(runs: Sequence[RunData], metric: str, upper: float | None = None) -> Curve:
    """The mean curve of ``metric`` over ``runs`` (one domain and condition), its band
    clipped to [0, ``upper``] (no upper bound when None)."""
    grid, values = run_values(runs, metric)
    mean, low, high, n = t_interval(values)
    low, high = np.maximum(low, 0.0), high if upper is None else np.minimum(high, upper)
    return Curve(
        runs[0].domain, runs[0].condition, metric, grid, mean, low, high, n, len(runs), values
    )


def write_csv(path: Path, curves: Sequence[Curve]) -> None:
    """Long form: one row per (domain, condition, metric, transitions); ``seeds`` is the
    condition's runs, ``n`` those that reach this point, ``low``/``high`` the clipped band."""
    with path.open("w", newline="") as handle:
        out = csv.writer(handle)
        out.writerow(
            ["domain", "condition", "metric", "transitions", "seeds", "n", "mean", "low", "high"]
        )
        for c in curves:
            for i in range(len(c.x)):
                out.writerow(
                    [c.domain, c.condition, c.metric, f"{c.x[i]:g}", c.seeds, int(c.n[i])]
                    + [_number(v) for v in (c.mean[i], c.low[i], c.high[i])]
                )


def _number(value: float) -> str:
    return "nan" if np.isnan(value) else f"{value:.6g}"
