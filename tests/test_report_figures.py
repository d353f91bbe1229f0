"""Figures that do not mislead (issue 17 item 4): what the curve figure draws, read back
from the matplotlib figure itself rather than from the CSVs."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.figure import Figure

from apl.report import plots
from apl.report.curves import Curve

TASKS = 50.0


def _curve(domain: str, condition: str, metric: str, seeds: int, end: float) -> Curve:
    """A curve with a band reaching past both ends of [0, TASKS] before clipping."""
    x = np.arange(0.0, end + 1, 10.0)
    mean = np.clip(x, 0, TASKS)
    return Curve(domain, condition, metric, x, mean, np.maximum(mean - 30, 0),
                 np.minimum(mean + 30, TASKS), np.full(len(x), seeds), seeds)  # fmt: skip


@pytest.fixture
def figure() -> Figure:
    curves = {
        ("pickplace1d", "main", "solved"): _curve("pickplace1d", "main", "solved", 1, 300),
        ("pickplace1d", "ask-all", "solved"): _curve("pickplace1d", "ask-all", "solved", 3, 60),
        ("two_rooms", "main", "solved"): _curve("two_rooms", "main", "solved", 3, 200),
        ("two_rooms", "ask-all", "solved"): _curve("two_rooms", "ask-all", "solved", 3, 200),
    }
    return plots.curve_figure(
        curves, ["pickplace1d", "two_rooms"], ["main", "ask-all"], [("solved", "solved")],
        plots.colours(["main", "ask-all"]), "Main results", {"solved": TASKS},
    )  # fmt: skip


def test_the_legend_gives_each_line_its_seeds(figure: Figure) -> None:
    (legend,) = figure.legends
    assert [t.get_text() for t in legend.get_texts()] == [
        "main (pickplace1d 1 seed, two_rooms 3 seeds)",
        "ask-all (3 seeds)",
    ]
    assert figure.get_suptitle() == "Main results"


def test_every_line_of_a_domain_spans_one_range_and_bands_stay_in_bounds(
    figure: Figure,
) -> None:
    pickplace, two_rooms = figure.axes
    assert pickplace.get_title() == "pickplace1d (to 60 transitions)"  # ask-all stops at 60
    for ax, end in ((pickplace, 60.0), (two_rooms, 200.0)):
        for line in ax.get_lines():
            assert np.asarray(line.get_xdata())[-1] == end  # main's 300 transitions are cut at 60
        assert ax.get_xlim()[1] == pytest.approx(1.02 * end)
        assert ax.get_ylim() == (0.0, TASKS)
        bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(bands) == 2
        for band in bands:
            y = np.concatenate([np.asarray(p.vertices)[:, 1] for p in band.get_paths()])
            assert y.min() >= 0.0 and y.max() <= TASKS


def test_seeds_label_counts_in_words() -> None:
    assert plots.seeds_label("glib", [("blocks", 1)]) == "glib (1 seed)"
    assert plots.seeds_label("glib", [("blocks", 2), ("two_rooms", 2)]) == "glib (2 seeds)"
