"""The report's figures: curves of a metric against transitions, and failure bars.

Figures are drawn on :class:`matplotlib.figure.Figure` objects, not through ``pyplot``,
so no global figure state or interactive backend is involved and a report can be written
from a worker or a test. A condition has one colour wherever it is drawn
(:func:`colours`), and each figure says in its legend what its lines, bands and bars are.

A curve figure draws each domain as a block of panels, one row per metric; where more
than one condition is compared with a base (Main against each baseline), each comparison
has its own column of panels (small multiples), so that no panel holds more than a few
overlapping bands. :func:`save` writes a figure as PNG, SVG or PDF.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from apl.config import APPROACHES
from apl.report.curves import Curve

#: the approaches' colours, in :data:`apl.config.APPROACHES`' order
APPROACH_COLOURS = (
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f",
)  # fmt: skip
#: the colours of other conditions (an approach with a departure: ``main (mlp)``), each
#: unlike every approach's
VARIANT_COLOURS = (
    "#000000", "#bcbd22", "#17becf", "#e6ab02", "#1b9e77", "#e7298a", "#4b0082", "#a6d854",
    "#b15928", "#708090", "#fb9a99",
)  # fmt: skip
#: the variants the study runs (docs/reproducing.md), each with a colour of its own
STUDY_COLOURS = dict(
    zip(
        (
            "main (mlp)",
            "main (label noise 0.1)",
            "main (label noise 0.2)",
            "main (bald queries, label noise 0.1)",
            "main (bald queries, label noise 0.2)",
            "main (transition noise 0.015)",
            "main (hybrid explorer)",
            "main (operator share 0.05)",
            "main (effect checks 3)",
            "ask-randomly (random query p 0.03)",
            "main (label noise 0.05)",
        ),
        VARIANT_COLOURS,
        strict=True,
    )
)

#: the file formats :func:`save` writes; the report's default is the first
FORMATS = ("png", "svg", "pdf")
#: a PNG's resolution
PNG_DPI = 200

#: what a curve figure's lines and bands are, in its legend's title
BAND_NOTE = "lines: mean over seeds; bands: 95% t-interval of the mean, clipped to the range"
SEED_NOTE = "bold lines: mean over seeds; thin lines: each seed"
#: what the failure bars are, in that figure's legend's title
BAR_NOTE = "bars: mean over seeds"

CurveKey = tuple[str, str, str]  # (domain, condition, metric)

#: a legend's layout at matplotlib's default 10-point font: inches a character takes (a
#: wide estimate), characters' width of an entry's line and padding, inches a row takes
LEGEND_IN_PER_CHAR = 0.075
LEGEND_HANDLE_CHARS = 8
LEGEND_ROW_IN = 0.25


def colours(conditions: Sequence[str]) -> dict[str, str]:
    """Each condition's colour, the same in every figure and every report: an approach's
    and a variant's the study runs are fixed (:data:`STUDY_COLOURS`); any other takes a
    colour by a checksum of its name, the next free one where a condition of this report
    already has it (every colour once before any twice)."""
    fixed = {**dict(zip(APPROACHES, APPROACH_COLOURS, strict=True)), **STUDY_COLOURS}
    taken = [fixed[c] for c in conditions if c in fixed]
    chosen: dict[str, str] = {}
    for cond in sorted(c for c in set(conditions) if c not in fixed):
        start = zlib.crc32(cond.encode())
        options = [VARIANT_COLOURS[(start + k) % len(VARIANT_COLOURS)]
                   for k in range(len(VARIANT_COLOURS))]  # fmt: skip
        used = [*taken, *chosen.values()]
        chosen[cond] = min(options, key=lambda c: used.count(c))  # the first least used
    return {c: fixed[c] if c in fixed else chosen[c] for c in conditions}


@dataclass(frozen=True)
class Panel:
    """One column of a domain's panels: its title and the conditions drawn in it."""

    title: str
    conditions: tuple[str, ...]


def panels(base: Sequence[str], groups: Mapping[str, Sequence[str]]) -> list[Panel]:
    """The base conditions with each group (title -> conditions) in a panel of its own,
    or with every group's conditions in one untitled panel where there is one group."""
    if len(groups) <= 1:
        return [Panel("", (*base, *(c for g in groups.values() for c in g)))]
    return [Panel(title, (*base, *group)) for title, group in groups.items()]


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
    columns: Sequence[Panel],
    metrics: Sequence[tuple[str, str]],
    colour: Mapping[str, str],
    title: str,
    top: Mapping[str, float] | None = None,
    per_seed: bool = False,
) -> Figure:
    """Mean lines with shaded 95% bands (clipped to the metric's range in :mod:`curves`),
    or with each seed's line where ``per_seed``.

    Each domain is a block of panels (a :class:`~matplotlib.figure.SubFigure` titled with
    the domain): one row per metric, one column per :class:`Panel`. With one column the
    domains stand side by side, with several (small multiples) one above another. In
    each domain every line is drawn over the same range of transitions, the
    :func:`common_range` of that domain's lines, so no approach looks better for having
    been run longer; each line is cut where its seeds stop counting, and the legend says
    how many seeds each line has (each domain's, where they differ) and what the lines
    and bands are. A condition that is one point is drawn as one. ``top`` caps a
    metric's axis (tasks solved at the number of tasks).
    """
    panel_w, panel_h = (4.4, 3.0) if len(columns) == 1 else (2.6, 2.0)
    block_w, block_h = panel_w * len(columns), panel_h * len(metrics) + 0.3
    across = len(columns) == 1
    width = block_w * (len(domains) if across else 1) + 1.0
    height = block_h * (1 if across else len(domains))
    fig = Figure(figsize=(width, height), layout="constrained")
    blocks = fig.subfigures(1 if across else len(domains), len(domains) if across else 1,
                            squeeze=False).ravel()  # fmt: skip
    shown: dict[str, list[tuple[str, int]]] = {}
    for block, domain in zip(blocks, domains, strict=True):
        drawn = dict.fromkeys(c for p in columns for c in p.conditions)
        here = [curves[(domain, c, m)] for c in drawn for m, _ in metrics
                if (domain, c, m) in curves]  # fmt: skip
        end = common_range(here)
        for cond in drawn:
            c = curves.get((domain, cond, metrics[0][0]))
            if c is not None:
                shown.setdefault(cond, []).append((domain, c.seeds))
        block.suptitle(domain if end is None else f"{domain} (to {end:g} transitions)")
        axes = block.subplots(len(metrics), len(columns), squeeze=False, sharex=True)
        for row, (metric, label) in enumerate(metrics):
            for col, panel in enumerate(columns):
                ax = axes[row][col]
                for cond in panel.conditions:
                    c = curves.get((domain, cond, metric))
                    if c is not None:
                        _draw(ax, c, colour[cond], end, per_seed)
                _frame(ax, (top or {}).get(metric), end)
                ax.set_xlabel("transitions" if row == len(metrics) - 1 else "")
                ax.set_ylabel(label if col == 0 else "")
                if row == 0 and panel.title:
                    ax.set_title(panel.title, fontsize=9)
    _curve_legend(fig, shown, colour, SEED_NOTE if per_seed else BAND_NOTE)
    fig.suptitle(title)
    return fig


def _frame(ax: Axes, top: float | None, end: float | None) -> None:
    """A panel's axes: from 0 to ``top``, over the domain's range with a margin for No
    Actions' point at 0, with a light grid."""
    ax.set_ylim(0, top)
    if end is not None and end > 0:
        ax.set_xlim(-0.02 * end, 1.02 * end)
    ax.grid(alpha=0.3)


def _curve_legend(
    fig: Figure, shown: Mapping[str, Sequence[tuple[str, int]]], colour: Mapping[str, str],
    note: str,
) -> None:  # fmt: skip
    """Below the panels, in as many columns as the longest label lets fit: at the right, a
    long legend beside one domain's panels ran into the title, centred over the figure."""
    handles = [Line2D([], [], color=colour[c], lw=2, marker="o", ms=0) for c in shown]
    labels = [seeds_label(c, counts) for c, counts in shown.items()]
    width, height = fig.get_size_inches()
    longest = max((len(label) for label in labels), default=1) + LEGEND_HANDLE_CHARS
    ncols = max(1, min(len(labels), int(width / (LEGEND_IN_PER_CHAR * longest))))
    if len(note) * LEGEND_IN_PER_CHAR > width:  # a narrow figure: a line per clause
        note = note.replace("; ", "\n")
    rows = math.ceil(len(labels) / ncols) + note.count("\n") + 1  # and the title's
    fig.set_size_inches(width, height + LEGEND_ROW_IN * rows)
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, title=note)


def _draw(ax: Axes, c: Curve, colour: str, end: float | None, per_seed: bool) -> None:
    if c.single_point:
        if per_seed:
            ax.plot(np.zeros(len(c.values)), c.values[:, 0], "o", color=colour, ms=3, alpha=0.6)
        err = None if np.isnan(c.low[0]) or per_seed else [
            [c.mean[0] - c.low[0]], [c.high[0] - c.mean[0]]]  # fmt: skip
        ax.errorbar(c.x, c.mean, yerr=err, color=colour, marker="o", capsize=4)
        return
    stop = min(c.full_until, end if end is not None else np.inf)
    keep = c.x <= stop
    x, mean, low, high = c.x[keep], c.mean[keep], c.low[keep], c.high[keep]
    values = c.values[:, keep]
    if x[-1] < stop:  # the last evaluation's value holds up to the range's end
        x = np.append(x, stop)
        mean, low, high = (np.append(a, a[-1]) for a in (mean, low, high))
        values = np.column_stack([values, values[:, -1]])
    if per_seed:
        for seed in values:
            ax.step(x, seed, where="post", color=colour, lw=0.6, alpha=0.5)
        ax.step(x, mean, where="post", color=colour, lw=2.0)
        return
    ax.step(x, mean, where="post", color=colour, lw=1.6)
    ax.fill_between(x, low, high, step="post", color=colour, alpha=0.2, lw=0)


#: the outcomes of a test task above "solved" (drawn in the condition's colour), bottom
#: to top: key, name, face colour, hatch
FAILURES = (
    ("execution_failures", "execution failure", "#bdbdbd", "////"),
    ("planning_failures", "planning failure", "#f0f0f0", ""),
)
#: the space between two conditions' bars, in bar widths
GROUP_GAP = 0.8
BAR_IN = 0.2
#: a domain's row of bars and their labels, in inches
ROW_IN = 3.4


@dataclass(frozen=True)
class BarGroup:
    """One condition's bars in a domain: a bar per budget, each (transitions, {outcome:
    mean over seeds}); ``label`` names the condition and its seeds."""

    condition: str
    label: str
    bars: tuple[tuple[float, Mapping[str, float]], ...]


def failure_figure(
    groups: Mapping[str, Sequence[BarGroup]],
    colour: Mapping[str, str],
    tasks: float,
    title: str,
) -> Figure:
    """Stacked bars, the paper's failure breakdown: a row per domain, in it one group of
    bars per condition, one bar per budget, each split into tasks solved (the condition's
    colour), execution failures and planning failures (means over seeds; the three add up
    to the evaluation tasks).

    A condition has bars only at the budgets all its runs reach (No Actions: 0), and the
    next group starts right after its last bar, so no panel has an empty place; each
    panel is as wide as its bars, so every bar is as wide as every other.
    """
    spans = {d: _positions(g)[-1][-1] + 1 if g else 1.0 for d, g in groups.items()}
    widest = max(spans.values())
    fig = Figure(figsize=(BAR_IN * widest + 1.4, ROW_IN * len(groups) + 0.4),
                 layout="constrained")  # fmt: skip
    rows = fig.subfigures(len(groups), 1, squeeze=False)[:, 0]
    for row, (domain, entries) in zip(rows, groups.items(), strict=True):
        rest = widest - spans[domain]
        if rest > 0:  # a narrower row: its panel ends with its last bar
            ax, filler = row.subplots(1, 2, width_ratios=[spans[domain], rest])
            filler.set_axis_off()
        else:
            ax = row.subplots()
        _bars(ax, entries, colour)
        ax.set_xlim(-0.5, spans[domain] - 0.5)
        ax.set_ylim(0, tasks)
        ax.set_ylabel(f"tasks (of {tasks:g})")
        ax.set_title(domain)
        ax.grid(alpha=0.3, axis="y")
    handles = [Patch(facecolor="#606060", edgecolor="#404040", lw=0.4)]
    handles += [Patch(facecolor=face, hatch=hatch, edgecolor="#404040", lw=0.4)
                for _, _, face, hatch in FAILURES]  # fmt: skip
    names = ["solved (the condition's colour)", *(name for _, name, _, _ in FAILURES)]
    fig.legend(handles, names, loc="outside lower center", ncols=3,
               title=f"{BAR_NOTE}, at the transitions under each bar")  # fmt: skip
    fig.suptitle(title)
    return fig


def _bars(ax: Axes, entries: Sequence[BarGroup], colour: Mapping[str, str]) -> None:
    """One domain's groups of stacked bars, each group's label below its budgets."""
    ticks, names = [], []
    for group, places in zip(entries, _positions(entries), strict=True):
        bottom = np.zeros(len(places))
        solved = [means.get("solved", np.nan) for _, means in group.bars]
        layers = [(np.nan_to_num(solved), colour[group.condition], "")]
        layers += [(np.nan_to_num([m.get(key, np.nan) for _, m in group.bars]), face, hatch)
                   for key, _, face, hatch in FAILURES]  # fmt: skip
        for height, face, hatch in layers:
            ax.bar(places, height, bottom=bottom, color=face, hatch=hatch, width=0.9,
                   edgecolor="#404040", lw=0.4)  # fmt: skip
            bottom += height
        ticks += places
        names += [f"{budget:g}" for budget, _ in group.bars]
        ax.annotate(group.label, (float(np.mean(places)), 0), xytext=(0, -24),
                    xycoords=("data", "axes fraction"), textcoords="offset points",
                    rotation=30, ha="right", va="top", fontsize=8,
                    color=colour[group.condition])  # fmt: skip
    ax.set_xticks(ticks, names, rotation=90, fontsize=6)


def _positions(groups: Sequence[BarGroup]) -> list[list[float]]:
    """Each group's bar centres: one bar width apart, :data:`GROUP_GAP` between groups."""
    out, x = [], 0.0
    for group in groups:
        out.append([x + i for i in range(len(group.bars))])
        x += len(group.bars) + GROUP_GAP
    return out


def save(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
    """Write ``fig`` as ``stem.png``, ``.svg``, ``.pdf`` (those of ``formats``): PNG at
    :data:`PNG_DPI`; SVG with its text as text and PDF with TrueType fonts, so both can be
    edited, and neither with a date, so the same figure gives the same file."""
    written = []
    dated: dict[str, dict[str, None]] = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "apl", "pdf.fonttype": 42}):
        for fmt in formats:
            path = stem.with_suffix(f".{fmt}")
            fig.savefig(path, format=fmt, dpi=PNG_DPI, metadata=dated.get(fmt))
            written.append(path)
    return written


def parse_formats(text: str) -> tuple[str, ...]:
    """``png,svg`` as ``("png", "svg")``; an unknown or missing format is a ValueError."""
    given = tuple(dict.fromkeys(f.strip().lower() for f in text.split(",") if f.strip()))
    unknown = [f for f in given if f not in FORMATS]
    if unknown or not given:
        what = f"unknown format {unknown[0]!r}" if unknown else "no format given"
        raise ValueError(
            f"--format {text!r}: {what}; give one or more of {', '.join(FORMATS)}, comma-separated"
        )
    return given
