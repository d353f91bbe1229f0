"""Checkpoints: everything a stopped run needs to continue as if it never stopped.

A checkpoint is plain JSON (never a pickle): the counters, the states of every random
generator, the learner's data (labelled atoms and transitions, with each state stored
once), and the samplers' memory (their weights as numbers). Classifiers are not stored:
their fits are deterministic given the data and the seed, so the resumed run rebuilds
exactly the classifiers it had. Samplers are, since a warm-started sampler depends on the
fits before it (:class:`~apl.learning.sampler_learning.SamplerMemory`); with them the
resumed run's retraining reuses exactly the samplers it had. It is written atomically
after every episode, with the sha256 of its own content (so a flipped byte or a lost key
is refused, not resumed from) and of the run's config (so a config.json changed since is
refused too); a checkpoint without either is refused. The file is read through
:mod:`apl.runfiles` (a regular file, bounded in size and depth, no NaN).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from apl.domain import Domain
from apl.io import atomic_write_text
from apl.learning.dataset import AtomDataset, Transition
from apl.learning.sampler_learning import SamplerMemory
from apl.runfiles import RunFileError, are_cost_points, read_json
from apl.structs import Action, GroundAtom, Object, State

VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that cannot be read; the message names the file and the problem."""


@dataclass
class Progress:
    """The counters of a run."""

    episode: int = 0
    transitions: int = 0
    query_cost: int = 0
    #: the part of ``query_cost`` that effect checks asked (``effect_checks``; 0 without)
    effect_check_queries: int = 0
    queries_per_predicate: dict[str, int] = field(default_factory=dict)
    metrics_lines: int = 0
    done: bool = False
    #: seconds the run has worked, over all its attempts (a record, not state)
    elapsed_s: float = 0.0
    #: [transitions, query cost] after each episode not evaluated since the last metrics
    #: line; the next line carries them, so the query cost curve has every episode
    query_cost_between: list[list[int]] = field(default_factory=list)


@dataclass
class Checkpoint:
    progress: Progress
    rngs: dict[str, Any]
    dataset: AtomDataset
    transitions: list[Transition]
    samplers: SamplerMemory = field(default_factory=SamplerMemory)
    #: :func:`config_digest` of the run's config (None only before it is written)
    config_sha256: str | None = None


def config_digest(config: Mapping[str, Any]) -> str:
    """The sha256 of a run's config (``LearnConfig.to_json()``), in canonical JSON."""
    return _sha256(json.dumps(config, sort_keys=True, separators=(",", ":")))


def _sha256(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


class _StateTable:
    """Numbers each distinct State object once, so shared states are stored once."""

    def __init__(self) -> None:
        self.index: dict[int, int] = {}
        self.rows: list[dict[str, Any]] = []

    def ref(self, state: State) -> int:
        key = id(state)
        if key not in self.index:
            self.index[key] = len(self.rows)
            self.rows.append({"types": {o.name: o.type.name for o in state}, "x": state.to_json()})
        return self.index[key]


def _action_json(action: Action) -> list[Any]:
    return [action.controller.name, [o.name for o in action.objects], list(action.params)]


def save(path: Path, checkpoint: Checkpoint) -> None:
    """Write :func:`dumps` of ``checkpoint`` to ``path`` atomically."""
    atomic_write_text(path, dumps(checkpoint))


def dumps(checkpoint: Checkpoint) -> str:
    """The checkpoint as JSON text (states stored once, referenced by number)."""
    table = _StateTable()
    labels = [
        [table.ref(ex.state), ex.atom.predicate.name, [o.name for o in ex.atom.objects], ex.label]
        for ex in checkpoint.dataset
    ]
    transitions = [
        [table.ref(t.state), _action_json(t.action), table.ref(t.next_state)]
        for t in checkpoint.transitions
    ]
    data = {
        "version": VERSION,
        "progress": checkpoint.progress.__dict__,
        "rngs": checkpoint.rngs,
        "states": table.rows,
        "labels": labels,
        "transitions": transitions,
        "samplers": checkpoint.samplers.to_json(),
        "config_sha256": checkpoint.config_sha256,
    }
    data["sha256"] = _sha256(json.dumps(data, separators=(",", ":")))
    return json.dumps(data, separators=(",", ":"))


def _read(path: Path) -> dict[str, Any]:
    """The checkpoint's JSON object, its version checked."""
    try:
        data = read_json(path)
    except RunFileError as err:
        raise CheckpointError(str(err)) from None
    if not isinstance(data, dict) or data.get("version") != VERSION:
        raise CheckpointError(f"{path}: not an apl checkpoint of version {VERSION}")
    return data


def _check_sums(path: Path, data: dict[str, Any], claimed: Any) -> str:
    """Refuse ``data`` (the checkpoint without its ``sha256``) unless it hashes to
    ``claimed`` and names its config's digest; returns that digest."""
    if not isinstance(claimed, str):
        raise CheckpointError(
            f"{path}: sha256: missing, so its content cannot be checked; restore it from a "
            "backup, or start the run again"
        )
    if claimed != _sha256(json.dumps(data, separators=(",", ":"))):
        raise CheckpointError(
            f"{path}: damaged: its content does not match the sha256 it was written with; "
            "restore it from a backup, or start the run again"
        )
    digest = data.get("config_sha256")
    if not isinstance(digest, str):
        raise CheckpointError(f"{path}: config_sha256: missing, so its config cannot be checked")
    return digest


def read_progress(path: Path) -> tuple[Progress, str]:
    """A checkpoint's counters and its config's digest, each checked (the checksums
    included), without the domain its states need: what ``apl results add`` reads."""
    data = _read(path)
    claimed = data.pop("sha256", None)
    try:
        progress = _progress(data.get("progress"))
    except CheckpointError as err:
        raise CheckpointError(f"{path}: {err}") from None
    return progress, _check_sums(path, data, claimed)


def load(path: Path, domain: Domain) -> Checkpoint:
    """Read a checkpoint written by :func:`save`, checking it against ``domain``."""
    data = _read(path)
    claimed = data.pop("sha256", None)  # the content as written hashes to this
    try:  # fields first, so that a damaged field is named; then the content's hash
        states = [_state(row, domain) for row in data["states"]]
        dataset = AtomDataset()
        for si, pred, names, label in data["labels"]:
            state = states[si]
            objs = _objects(state, names)
            dataset.add(state, GroundAtom(domain.predicate(pred), objs), bool(label))
        transitions = []
        for si, (ctrl, names, params), sj in data["transitions"]:
            state = states[si]
            action = domain.controller(ctrl).action(_objects(state, names), params)
            transitions.append(Transition(state, action, states[sj]))
        progress = _progress(data["progress"])
        rngs = _rngs(data["rngs"])
        controllers = {c.name: c for c in domain.controllers}
        samplers = SamplerMemory.from_json(data.get("samplers", {}), controllers)
    except CheckpointError as err:
        raise CheckpointError(f"{path}: {err}") from None
    except (KeyError, IndexError, TypeError, ValueError, RuntimeError, AttributeError) as err:
        raise CheckpointError(f"{path}: damaged or from another domain: {err}") from None
    config_sha256 = _check_sums(path, data, claimed)
    return Checkpoint(progress, rngs, dataset, transitions, samplers, config_sha256)


_COUNTERS = ("episode", "transitions", "query_cost", "effect_check_queries", "metrics_lines")


def _progress(data: Any) -> Progress:
    """The counters, refused unless each has its type and range: a resumed run acts on
    them (``metrics_lines`` decides how much of metrics.jsonl is kept)."""
    if not isinstance(data, dict):
        raise CheckpointError(f"'progress' must be an object, got {type(data).__name__}")
    unknown = set(data) - set(Progress.__dataclass_fields__)
    if unknown:
        raise CheckpointError(f"'progress' has unknown field(s) {', '.join(sorted(unknown))}")
    for name in _COUNTERS:
        value = data.get(name, 0)
        if type(value) is not int or value < 0:
            raise CheckpointError(
                f"progress.{name} must be a whole number >= 0, got {json.dumps(value)}"
            )
    per_predicate = data.get("queries_per_predicate", {})
    if not isinstance(per_predicate, dict) or not all(
        isinstance(k, str) and type(v) is int and v >= 0 for k, v in per_predicate.items()
    ):
        raise CheckpointError(
            "progress.queries_per_predicate must map predicate names to whole numbers >= 0"
        )
    if not are_cost_points(data.get("query_cost_between", [])):
        raise CheckpointError(
            "progress.query_cost_between must list [transitions, query cost] pairs of whole "
            "numbers >= 0"
        )
    if type(data.get("done", False)) is not bool:
        raise CheckpointError(f"progress.done must be true or false, got {data['done']!r}")
    elapsed = data.get("elapsed_s", 0.0)
    if type(elapsed) not in (int, float) or not 0 <= elapsed < float("inf"):
        raise CheckpointError(f"progress.elapsed_s must be seconds >= 0, got {elapsed!r}")
    return Progress(**data)


def _rngs(data: Any) -> dict[str, Any]:
    """The generators' states, each checked by loading it into a fresh generator of the
    kind the loop uses (numpy's PCG64), so a damaged one is named here, not at use."""
    if not isinstance(data, dict):
        raise CheckpointError(f"'rngs' must be an object, got {type(data).__name__}")
    for name in ("loop", "explore"):
        if name not in data:
            raise CheckpointError(f"rngs.{name} is missing")
        try:
            np.random.PCG64().state = data[name]
        except (TypeError, ValueError, KeyError) as err:
            raise CheckpointError(
                f"rngs.{name} is not a random generator's state ({type(err).__name__}: {err})"
            ) from None
    return data


def _state(row: dict[str, Any], domain: Domain) -> State:
    objects = [Object(name, domain.type(t)) for name, t in row["types"].items()]
    return State.from_json(row["x"], objects)


def _objects(state: State, names: list[str]) -> tuple[Object, ...]:
    by_name = {o.name: o for o in state}
    return tuple(by_name[n] for n in names)
