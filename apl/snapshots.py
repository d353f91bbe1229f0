"""Classifier snapshots over a pose-by-pose grid, for the paper's Figure 4.

Figure 4 (``fig:exploration_over_time``) shows, as exploration goes on, how PickPlace1D's
``Covers(block, target)`` classifier sees the plane of (block pose, target pose): the
expert's interpretation, the ensemble's mean probability, its entropy, and the labelled
atoms so far. The classifiers are not stored by a run (they are rebuilt from the
checkpoint's data), so the loop calls :func:`save_snapshot` after each retraining and the
grid is evaluated then.

Which predicates: every binary predicate whose two argument types each have a ``pose``
feature (PickPlace1D's ``Covers``; no predicate of Blocks or Two Rooms qualifies). The
grid varies the two poses over ``[0, 1]`` (PickPlace1D's line); every other feature (the
widths) is held at its value in the predicate's first labelled atom, so one run's
snapshots share one slice of the input space. The labelled points are all of the
predicate's labelled atoms, whatever their other features: a projection onto the plane.

Snapshots are taken at episodes 0, 1, 2, 5, 10, 20, 50, 100, 200, 500, ... (see
:func:`scheduled`), each one file ``snapshots/<Pred>_ep<NNNN>.npz`` holding plain arrays
(strings as unicode arrays, so ``np.load`` needs no pickle):

    x, y          the grid's poses of the first and second argument, shape (r,)
    mean          P(true) of the learned classifier, shape (r, r), indexed [y, x], float32
    entropy       the entropy of ``mean`` in nats (at most ln 2)
    expert        the expert's interpretation on the grid, as 0/1
    points        the labelled atoms' poses (first argument, second argument), shape (n, 2)
    labels        their labels, 0/1, shape (n,)
    episode, predicate, arg_types, reference (the held features, one row of classifier input)

Evaluating the grid neither draws random numbers nor changes the models, so runs with and
without snapshots learn the same.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Any

import numpy as np

from apl.domain import Domain
from apl.io import atomic_write_bytes
from apl.learning.features import relational_features
from apl.learning.interpretation import binary_entropy
from apl.learning.models import Models
from apl.rundir import RunDir
from apl.runfiles import RunFileError, read_bytes
from apl.structs import GroundAtom, Predicate, State

POSE = "pose"
RESOLUTION = 64


def scheduled(episode: int) -> bool:
    """Whether ``episode`` is on the snapshot schedule: 0 and 1, 2, 5 times a power of ten."""
    if episode == 0:
        return True
    while episode % 10 == 0:
        episode //= 10
    return episode in (1, 2, 5)


def pose_predicates(predicates: tuple[Predicate, ...]) -> list[Predicate]:
    """The binary predicates whose two argument types both have a ``pose`` feature."""
    return [p for p in predicates if p.arity == 2 and all(POSE in t.feature_names for t in p.types)]


def save_snapshot(run_dir: Path, episode: int, learner_models: Models, domain: Domain) -> None:
    """Write the grid snapshot of every pose predicate, if ``episode`` is on the schedule."""
    if not scheduled(episode):
        return
    for predicate in pose_predicates(learner_models.predicates):
        arrays = _grid(predicate, learner_models, domain, RESOLUTION)
        buffer = io.BytesIO()
        np.savez_compressed(buffer, episode=np.array(episode), **arrays)
        atomic_write_bytes(RunDir(run_dir).snapshot(predicate.name, episode), buffer.getvalue())


def read_snapshot(path: Path) -> dict[str, np.ndarray]:
    """A snapshot's arrays, checked: a regular file no larger than its cap
    (:mod:`apl.runfiles`), an npz numpy reads without pickles, with the arrays the Covers
    figure draws in their shapes (a results cell's lack ``entropy``); refused in one line
    naming the file otherwise."""
    data = read_bytes(path)
    try:
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except Exception as err:  # numpy's ValueError, zipfile's BadZipFile, zlib's error, ...
        raise RunFileError(f"{path}: not a snapshot numpy can read ({err})") from None
    for key in ("x", "y", "mean", "expert", "points", "labels", "episode", "predicate",
                "arg_types"):  # fmt: skip
        if key not in arrays:
            raise RunFileError(f"{path}: {key}: missing")
    numeric = ("x", "y", "mean", "expert", "points", "labels", "episode", "entropy")
    for key in numeric:
        if key in arrays and (
            arrays[key].dtype.kind not in "biuf" or not np.isfinite(arrays[key]).all()
        ):
            raise RunFileError(f"{path}: {key}: not finite numbers")
    grid = (arrays["y"].size, arrays["x"].size)
    shapes = {"mean": grid, "expert": grid, "episode": (), "arg_types": (2,)}
    if "entropy" in arrays:
        shapes["entropy"] = grid
    shapes["points"] = (arrays["labels"].size, 2)
    shapes["labels"] = (arrays["labels"].size,)
    for key, shape in shapes.items():
        if arrays[key].shape != shape:
            raise RunFileError(f"{path}: {key}: shape {arrays[key].shape}, not {shape}")
    if arrays["predicate"].dtype.kind != "U" or arrays["arg_types"].dtype.kind != "U":
        raise RunFileError(f"{path}: predicate, arg_types: not text")
    return arrays


def _grid(predicate: Predicate, models: Models, domain: Domain, resolution: int) -> dict[str, Any]:
    first, second = predicate.types
    X, y = models.dataset.xy(predicate)
    col_x = first.feature_index(POSE)
    col_y = first.dim + second.feature_index(POSE)
    poses = np.linspace(0.0, 1.0, resolution)
    grid_y, grid_x = np.meshgrid(poses, poses, indexing="ij")
    plain = np.tile(X[0, : first.dim + second.dim], (grid_x.size, 1))
    plain[:, col_x] = grid_x.ravel()
    plain[:, col_y] = grid_y.ravel()
    rows = relational_features(plain, predicate.types)  # what the classifier takes
    classifier = models.interpretation[predicate].classifier
    mean = np.asarray(classifier.predict_proba(rows))[:, 1]
    reference = next(ex for ex in models.dataset if ex.atom.predicate == predicate)
    return {
        "x": poses,
        "y": poses,
        "mean": mean.reshape(grid_x.shape).astype(np.float32),
        "entropy": binary_entropy(mean).reshape(grid_x.shape).astype(np.float32),
        "expert": _expert(reference.atom, plain, first.dim, domain).reshape(grid_x.shape),
        "points": X[:, [col_x, col_y]],
        "labels": y,
        "predicate": np.array(predicate.name),
        "arg_types": np.array([first.name, second.name]),
        "reference": X[0],
    }


def _expert(atom: GroundAtom, rows: np.ndarray, split: int, domain: Domain) -> np.ndarray:
    """The expert's answer for ``atom``'s objects carrying each row's features."""
    first, second = atom.objects
    classify = domain.expert_interpretation()[atom.predicate]
    out = np.empty(len(rows), dtype=np.int8)
    for i, row in enumerate(rows):
        state = State({first: row[:split], second: row[split:]})
        out[i] = bool(classify(state, [atom.objects])[0])
    return out
