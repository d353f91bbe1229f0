"""The paper's Figure 4: a pose predicate's classifier over the (pose, pose) plane in time.

Drawn from the snapshots a run writes (:mod:`apl.snapshots`): for a few episodes, one row
each, the expert's interpretation, the classifier's mean P(true) and its entropy, with
the labelled atoms so far marked (green positive, red negative). The episodes shown are
the first and last snapshots and, between them, up to two more evenly spaced by index.

The CSV has one row per snapshot of the run (not only the ones drawn): the labelled
atoms so far, the share of the grid where the classifier agrees with the expert (mean
above 0.5 against the expert's answer), the mean entropy, and the share of the grid whose
entropy exceeds the run's query threshold α, i.e. where the entropy policy would still ask.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from apl.learning.interpretation import binary_entropy
from apl.report.runs import RunData
from apl.rundir import RunDir
from apl.snapshots import read_snapshot

POSITIVE, NEGATIVE = "#2ca02c", "#d62728"


def snapshot_files(run: RunData) -> dict[str, list[Path]]:
    """Predicate name -> its snapshot files, in episode order."""
    found: dict[str, list[Path]] = {}
    for path in RunDir(run.path).snapshot_files():
        found.setdefault(path.stem.rpartition("_ep")[0], []).append(path)
    return found


def pick(files: Sequence[Path], k: int = 4) -> list[Path]:
    """The first and last, and evenly spaced ones between, ``k`` at most."""
    if len(files) <= k:
        return list(files)
    index = np.unique(np.linspace(0, len(files) - 1, k).round().astype(int))
    return [files[i] for i in index]


def load(path: Path) -> dict[str, Any]:
    """A snapshot's arrays; ``mean`` as float64, and ``entropy`` computed from it where the
    file has none (a results cell's snapshots: :func:`apl.results.compact_snapshot`)."""
    snap: dict[str, Any] = read_snapshot(path)
    snap["mean"] = snap["mean"].astype(np.float64)
    if "entropy" not in snap:
        snap["entropy"] = binary_entropy(snap["mean"])
    return snap


def figure(run: RunData, files: Sequence[Path]) -> Figure:
    snaps = [load(p) for p in pick(files)]
    first, second = (str(t) for t in snaps[0]["arg_types"])
    predicate = str(snaps[0]["predicate"])
    columns = (  # key, title, colour map, its top, its label
        ("expert", "expert's interpretation", "Greys", 1.0, "true (1) or false (0)"),
        ("mean", f"{run.config.classifier}: mean", "Greys", 1.0, "P(true)"),
        ("entropy", "entropy", "magma", float(np.log(2)), "entropy of the mean (nats)"),
    )
    fig = Figure(figsize=(10.5, 3.1 * len(snaps) + 1.2), layout="constrained")
    axes = fig.subplots(len(snaps), 3, squeeze=False)
    for row, snap in enumerate(snaps):
        positive = snap["labels"] == 1
        for col, (key, title, cmap, vmax, bar) in enumerate(columns):
            ax = axes[row][col]
            image = ax.imshow(
                snap[key], origin="lower", extent=(0, 1, 0, 1), cmap=cmap, vmin=0, vmax=vmax
            )
            for mask, colour in ((~positive, NEGATIVE), (positive, POSITIVE)):
                pts = snap["points"][mask]
                ax.scatter(pts[:, 0], pts[:, 1], s=14, c=colour, edgecolors="white", lw=0.4)
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_xlabel(f"{first} pose")
            ax.set_ylabel(f"episode {int(snap['episode'])}\n{second} pose" if col == 0 else "")
            if row == 0:
                ax.set_title(title)
            if row == len(snaps) - 1:
                fig.colorbar(image, ax=axes[:, col], location="bottom", shrink=0.8, label=bar)
    handles = [
        Line2D([], [], ls="", marker="o", color=POSITIVE, label="labelled true"),
        Line2D([], [], ls="", marker="o", color=NEGATIVE, label="labelled false"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=2)
    fig.suptitle(
        f"{predicate} in {run.domain}, {run.condition}, seed {run.config.seed}\n"
        "(the other features held as in the first labelled atom)"
    )
    return fig


def rows(run: RunData, files: Sequence[Path]) -> list[dict[str, Any]]:
    out = []
    for path in files:
        snap = load(path)
        agree = (snap["mean"] > 0.5) == (snap["expert"] == 1)
        out.append(
            {
                "episode": int(snap["episode"]),
                "labelled": len(snap["labels"]),
                "labelled_true": int(snap["labels"].sum()),
                "agreement": float(agree.mean()),
                "mean_entropy": float(snap["entropy"].mean()),
                "above_alpha": float((snap["entropy"] > run.config.alpha).mean()),
            }
        )
    return out


def write_csv(path: Path, table: Sequence[dict[str, Any]]) -> None:
    with path.open("w", newline="") as handle:
        out = csv.DictWriter(handle, fieldnames=list(table[0]))
        out.writeheader()
        for row in table:
            out.writerow({k: f"{v:.4f}" if isinstance(v, float) else v for k, v in row.items()})
