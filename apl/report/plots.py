"""Curve figures: one column per domain, one row per metric, one line per condition.

Figures are drawn on :class:`matplotlib.figure.Figure` objects, not through ``pyplot``,
so no global figure state or interactive backend is involved and a report can be written
from a worker or a test. Each condition keeps one colour across every figure of a report.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from apl.config import APPROACHES
from apl.report.curves import Curve

PALETTE = (
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
    "#7f7f7f", "#000000", "#bcbd22", "#a6761d", "#1b9e77",
)  # fmt: skip

CurveKey = tuple[str, str, str]  # (domain, condition, metric)

#: a legend's layout at matplotlib's default 10-point font: inches a character takes (a
#: wide estimate), characters' width of an entry's line and padding, inches a row takes
LEGEND_IN_PER_CHAR = 0.075
LEGEND_HANDLE_CHARS = 8
LEGEND_ROW_IN = 0.25


def colours(conditions: Sequence[str]) -> dict[str, str]:
    """The paper's approaches keep one colour in every report; variants take the rest."""
    fixed = {a: PALETTE[i] for i, a in enumerate(APPROACHES)}
    rest = [c for c in conditions if c not in fixed]
    spare = PALETTE[len(fixed) :]
    return {**fixed, **{c: spare[i % len(spare)] for i, c in enumerate(rest)}}


def common_range(curves: Sequence[Curve]) -> float | None:
    """How far every line of a panel reaches with all its seeds; None without such a line.

    Lines of one point (No Actions) do not count: they are drawn as a point at 0.
    """
    ends = [c.full_until for c in curves if not c.single_point]
    return min(ends) if ends else None


def seeds_label(cond: str, counts: Sequence[tuple[str, int]]) -> str:
    """A legend entry with the seeds behind the line: ``main (3 seeds)``, or each domain's
    where they differ (``main (pickplace1d 1 seed, two_rooms 3 seeds)``)."""
    if len({n for _, n in counts}) == 1:
        return f"{cond} ({_seeds(counts[0][1])})"
    return f"{cond} ({', '.join(f'{domain} {_seeds(n)}' for domain, n in counts)})"


def _seeds(n: int) -> str:
    return f"{n} seed{'' if n == 1 else 's'}"


def curve_figure(
    curves: Mapping[CurveKey, Curve],
    domains: Sequence[str],
    conditions: Sequence[str],
    metrics: Sequence[tuple[str, str]],
    colour: Mapping[str, str],
    title: str,
    top: Mapping[str, float] | None = None,
) -> Figure:
    """Mean lines with shaded 95% bands (clipped to the metric's range in :mod:`curves`).

    In each domain every line is drawn over the same range of transitions, the
    :func:`common_range` of that domain's lines, so no approach looks better for having
    been run longer; each line is cut where its seeds stop counting, and the legend says
    how many seeds each line has (each domain's, where they differ). A
    condition that is one point is drawn as one. ``top`` caps a metric's axis (tasks
    solved at the number of tasks).
    """
    width, height = 4.4 * len(domains) + 1.0, 3.0 * len(metrics)
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(len(metrics), len(domains), squeeze=False)
    shown: dict[str, list[tuple[str, int]]] = {}
    for col, domain in enumerate(domains):
        here = [curves[(domain, c, m)] for c in conditions for m, _ in metrics
                if (domain, c, m) in curves]  # fmt: skip
        end = common_range(here)
        for row, (metric, label) in enumerate(metrics):
            ax = axes[row][col]
            for cond in conditions:
                c = curves.get((domain, cond, metric))
                if c is None:
                    continue
                _draw(ax, c, colour[cond], end)
                if row == 0:
                    shown.setdefault(cond, []).append((domain, c.seeds))
            ax.set_ylim(0, (top or {}).get(metric))
            if end is not None and end > 0:
                ax.set_xlim(-0.02 * end, 1.02 * end)  # a margin: No Actions' point is at 0
            ax.set_xlabel("transitions")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
            if row == 0:
                ax.set_title(domain if end is None else f"{domain} (to {end:g} transitions)")
    handles = [Line2D([], [], color=colour[c], lw=2, marker="o", ms=0) for c in shown]
    labels = [seeds_label(c, counts) for c, counts in shown.items()]
    # below the panels, in as many columns as the longest label lets fit: at the right, a
    # long legend beside one domain's panels ran into the title, centred over the figure
    longest = max((len(label) for label in labels), default=1) + LEGEND_HANDLE_CHARS
    ncols = max(1, min(len(labels), int(width / (LEGEND_IN_PER_CHAR * longest))))
    fig.set_size_inches(width, height + LEGEND_ROW_IN * math.ceil(len(labels) / ncols))
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols)
    fig.suptitle(title)
    return fig


def _draw(ax: Axes, c: Curve, colour: str, end: float | None) -> None:
    if c.single_point:
        err = None if np.isnan(c.low[0]) else [[c.mean[0] - c.low[0]], [c.high[0] - c.mean[0]]]
        ax.errorbar(c.x, c.mean, yerr=err, color=colour, marker="o", capsize=4)
        return
    stop = min(c.full_until, end if end is not None else np.inf)
    keep = c.x <= stop
    x, mean, low, high = c.x[keep], c.mean[keep], c.low[keep], c.high[keep]
    if x[-1] < stop:  # the last evaluation's value holds up to the range's end
        x = np.append(x, stop)
        mean, low, high = (np.append(a, a[-1]) for a in (mean, low, high))
    ax.step(x, mean, where="post", color=colour, lw=1.6)
    ax.fill_between(x, low, high, step="post", color=colour, alpha=0.2, lw=0)


#: the outcome of a test task, bottom to top, and its colour in the failure bars
OUTCOMES = (
    ("solved", "solved", "#2ca02c"),
    ("execution_failures", "execution failure", "#ff7f0e"),
    ("planning_failures", "planning failure", "#d62728"),
)


def failure_figure(
    bars: Mapping[tuple[str, float], Sequence[tuple[str, Mapping[str, float]]]],
    domains: Sequence[str],
    budgets: Mapping[str, Sequence[float]],
    tasks: float,
    title: str,
) -> Figure:
    """Stacked bars, the paper's failure breakdown: for each domain (column) and budget
    (row), one bar per approach split into tasks solved, execution failures and planning
    failures (means over seeds; the three add up to the evaluation tasks).

    ``bars[(domain, budget)]`` lists (label, {outcome: mean}) in the order drawn.
    """
    rows = max(len(b) for b in budgets.values())
    # bar places per panel: a panel with fewer bars keeps the others' bar width
    slots = max((len(entries) for entries in bars.values()), default=1)
    fig = Figure(figsize=(4.6 * len(domains) + 1.8, 2.6 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, len(domains), squeeze=False)
    for col, domain in enumerate(domains):
        for row in range(rows):
            ax = axes[row][col]
            if row >= len(budgets[domain]):
                ax.set_axis_off()
                continue
            budget = budgets[domain][row]
            entries = bars.get((domain, budget), [])
            labels = [label for label, _ in entries]
            bottom = np.zeros(len(entries))
            for key, _name, colour in OUTCOMES:
                height = np.array([means.get(key, np.nan) for _, means in entries])
                ax.bar(labels, np.nan_to_num(height), bottom=bottom, color=colour, width=0.7)
                bottom += np.nan_to_num(height)
            ax.set_ylim(0, tasks)
            ax.set_xlim(-0.5, slots - 0.5)
            ax.set_ylabel(f"tasks at {budget:g}\ntransitions")
            ax.tick_params(axis="x", labelrotation=60, labelsize=7)
            ax.grid(alpha=0.3, axis="y")
            if row == 0:
                ax.set_title(domain)
    handles = [Line2D([], [], color=c, lw=8) for _, _, c in OUTCOMES]
    fig.legend(handles, [n for _, n, _ in OUTCOMES], loc="outside right upper")
    fig.suptitle(title)
    return fig


def save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=110)
    return path
