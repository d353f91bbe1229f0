"""Figures that do not mislead and are fit for a paper: what each figure draws, read back
from the matplotlib figure itself (or the SVG and PDF written) rather than from the CSVs.

A condition keeps its colour in every figure and every report; each figure says what its
lines, bands and bars are; Main is drawn against each baseline in a panel of its own; the
failure bars leave no empty place; ``--format svg,pdf`` writes vector files.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pytest
from matplotlib.collections import PolyCollection
from matplotlib.colors import to_hex
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from reliability_support import apl_here, one_line_error
from test_report import write_run

from apl.report import plots, write_report
from apl.report.curves import Curve

TASKS = 50.0


def _curve(domain: str, condition: str, metric: str, seeds: int, end: float) -> Curve:
    """A curve with a band reaching past both ends of [0, TASKS] before clipping."""
    x = np.arange(0.0, end + 1, 10.0)
    mean = np.clip(x, 0, TASKS)
    return Curve(domain, condition, metric, x, mean, np.maximum(mean - 30, 0),
                 np.minimum(mean + 30, TASKS), np.full(len(x), seeds), seeds,
                 np.tile(mean, (seeds, 1)))  # fmt: skip


@pytest.fixture
def figure() -> Figure:
    curves = {
        ("pickplace1d", "main", "solved"): _curve("pickplace1d", "main", "solved", 1, 300),
        ("pickplace1d", "ask-all", "solved"): _curve("pickplace1d", "ask-all", "solved", 3, 60),
        ("two_rooms", "main", "solved"): _curve("two_rooms", "main", "solved", 3, 200),
        ("two_rooms", "ask-all", "solved"): _curve("two_rooms", "ask-all", "solved", 3, 200),
    }
    return plots.curve_figure(
        curves, ["pickplace1d", "two_rooms"], plots.panels(["main"], {"": ["ask-all"]}),
        [("solved", "solved")], plots.colours(["main", "ask-all"]), "Main results",
        {"solved": TASKS},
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
    titles = [block.get_suptitle() for block in figure.subfigs]
    assert titles == ["pickplace1d (to 60 transitions)", "two_rooms (to 200 transitions)"]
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


# -- figures fit for a paper: colours, notes, small multiples, formats, no empty slots ----


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """PickPlace1D main and three baselines, main (mlp), and main with two noise levels;
    Blocks without No Actions."""
    root = tmp_path_factory.mktemp("runs")
    for seed in (0, 1):
        for approach in ("main", "ask-all", "glib", "no-actions"):
            write_run(root, "pickplace1d", approach, seed)
        write_run(root, "pickplace1d", "main", seed, classifier="mlp")
        for noise in (0.1, 0.2):
            write_run(root, "pickplace1d", "main", seed, label_noise=noise)
            write_run(root, "pickplace1d", "main", seed, label_noise=noise, query_policy="bald")
        for approach in ("main", "ask-all"):
            write_run(root, "blocks", approach, seed)
    return root


def drawn(
    runs: Path, out: Path, monkeypatch: pytest.MonkeyPatch, **options: Any
) -> dict[str, Figure]:
    """Every figure a report of ``runs`` draws, by file name, kept as it is saved."""
    figures: dict[str, Figure] = {}
    save = plots.save

    def keep(fig: Figure, stem: Path, formats: Sequence[str]) -> list[Path]:
        figures[stem.name] = fig
        return save(fig, stem, formats)

    monkeypatch.setattr(plots, "save", keep)
    write_report([runs], out, **options)
    return figures


def legend_colours(fig: Figure) -> dict[str, str]:
    """Condition -> colour, from a curve figure's legend (``main (2 seeds)`` -> ``main``)."""
    (legend,) = fig.legends
    return {
        text.get_text().rsplit(" (", 1)[0]: to_hex(handle.get_color())
        for text, handle in zip(legend.get_texts(), legend.legend_handles, strict=True)
        if isinstance(handle, Line2D)
    }


def test_a_condition_has_one_colour_in_every_figure_and_every_report(
    runs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    figures = drawn(runs, tmp_path / "all", monkeypatch)
    seen: dict[str, set[str]] = {}
    for name, fig in figures.items():
        if name in ("failures", "covers"):
            continue
        legend = legend_colours(fig)
        for cond, colour in legend.items():
            seen.setdefault(cond, set()).add(colour)
        for line in (ln for ax in fig.axes for ln in ax.get_lines()):
            assert to_hex(line.get_color()) in legend.values(), name  # every line in the legend
    assert {"main", "main (mlp)", "main (label noise 0.1)"} <= seen.keys()
    assert all(len(c) == 1 for c in seen.values()), seen
    # the failure bars: each condition's label and tasks solved in its colour
    labels = {t.get_text().rsplit(" (", 1)[0]: to_hex(t.get_color())
              for ax in figures["failures"].axes for t in ax.texts}  # fmt: skip
    assert labels == {c: next(iter(seen[c])) for c in labels}
    assert set(labels) == {"main", "glib", "no-actions", "ask-all"}
    # a report of fewer conditions gives each the same colour
    alone = tmp_path / "alone"
    for cond in ("main", "main_(mlp)"):
        shutil.copytree(runs / "pickplace1d" / cond, alone / "pickplace1d" / cond)
    few = legend_colours(drawn(alone, tmp_path / "few", monkeypatch)["ensemble_ablation"])
    assert few == {c: next(iter(seen[c])) for c in ("main", "main (mlp)")}
    assert len(set(plots.colours(list(seen)).values())) == len(seen)  # none shares one


def test_every_figure_says_what_its_lines_bands_and_bars_are(
    runs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    for per_seed, note in ((False, "95% t-interval"), (True, "thin lines: each seed")):
        figures = drawn(runs, tmp_path / str(per_seed), monkeypatch, per_seed=per_seed)
        for name, fig in figures.items():
            if name == "covers":
                continue
            (legend,) = fig.legends
            title = legend.get_title().get_text()
            assert ("mean over seeds" if name == "failures" else note) in title, name
    # with each seed's line: two seeds and the mean for each condition in a panel
    ablation = figures["ensemble_ablation"].axes[0]
    assert len(ablation.get_lines()) == 2 * (2 + 1)
    assert not [c for c in ablation.collections if isinstance(c, PolyCollection)]


def test_main_is_drawn_against_each_baseline_in_a_panel_of_its_own(
    runs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    figures = drawn(runs, tmp_path / "report", monkeypatch)
    main, blocks = figures["main_results"].subfigs
    assert main.get_suptitle().startswith("pickplace1d") and blocks.get_suptitle()[:6] == "blocks"
    top = main.axes[:3]  # tasks solved: a panel per baseline, each with main and that one
    assert [ax.get_title() for ax in top] == ["vs glib", "vs no-actions", "vs ask-all"]
    for ax in top:
        bands = [c for c in ax.collections if isinstance(c, PolyCollection)]
        assert len(ax.get_lines()) + len(bands) >= 2 and len(bands) <= 2
    # query policies under label noise: a panel per noise level, with and without BALD
    policies = figures["noisy_labels_query_policies"].subfigs[0].axes[:2]
    assert [ax.get_title() for ax in policies] == ["label noise 0.1", "label noise 0.2"]
    assert all(len(ax.get_lines()) == 3 for ax in policies)


def test_the_failure_bars_leave_no_empty_place_and_are_all_one_width(
    runs: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """No Actions has one bar (it takes no transitions) and Blocks has two conditions of
    PickPlace1D's four: the bars of a panel follow one another and its axis ends at its
    last bar; every bar is as wide on the page as every other."""
    fig = drawn(runs, tmp_path / "report", monkeypatch)["failures"]
    fig.canvas.draw()
    panels = [ax for ax in fig.axes if ax.axison]
    assert len(panels) == 2
    widths = set()
    for ax in panels:
        bars = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_height() > 0]
        centres = sorted({round(b.get_x() + b.get_width() / 2, 6) for b in bars})
        assert max(np.diff(centres)) <= 1 + plots.GROUP_GAP + 1e-9
        assert ax.get_xlim() == pytest.approx((centres[0] - 0.5, centres[-1] + 0.5))
        widths |= {round(b.get_window_extent().width, 1) for b in bars}
    assert max(widths) - min(widths) <= 1.0, widths
    pickplace = [t.get_text() for t in panels[0].texts]
    assert pickplace[2] == "no-actions (2 seeds)"
    assert [t.get_text() for t in panels[0].get_xticklabels()].count("0") == 4


def test_report_writes_svg_and_pdf_files_that_read_back(tmp_path: Path, runs: Path) -> None:
    done = apl_here("report", runs, "--out", tmp_path / "r", "--format", "svg,pdf")
    assert done.returncode == 0, done.stderr
    out = tmp_path / "r"
    assert not list(out.glob("*.png"))
    for stem in ("main_results", "failures", "ensemble_ablation", "noisy_labels"):
        svg = ElementTree.parse(out / f"{stem}.svg").getroot()
        assert svg.tag == "{http://www.w3.org/2000/svg}svg"
        text = " ".join("".join(t.itertext()) for t in svg.iter("{http://www.w3.org/2000/svg}text"))
        assert ("mean over seeds" if stem == "failures" else "95% t-interval") in text
        pdf = (out / f"{stem}.pdf").read_bytes()
        assert pdf.startswith(b"%PDF-") and b"startxref" in pdf[-64:]
        assert pdf.rstrip().endswith(b"%%EOF")
    summary = (out / "summary.md").read_text()
    assert "![Main results](main_results.svg)" in summary
    assert "Also as [PDF](main_results.pdf)" in summary
    again = tmp_path / "again"  # the same figure gives the same vector files
    assert apl_here("report", runs, "--out", again, "--format", "svg,pdf").returncode == 0
    for name in ("main_results.svg", "failures.pdf"):
        assert (again / name).read_bytes() == (out / name).read_bytes()
    line = one_line_error(apl_here("report", runs, "--out", tmp_path / "x", "--format", "png,jpg"))
    assert "unknown format 'jpg'; give one or more of png, svg, pdf" in line
