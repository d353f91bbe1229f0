"""Damage to a finished run's files, and the five commands that read them.

``DAMAGES`` names each kind of damage tried on each file of a run folder (cut short, not
UTF-8, a folder or a FIFO or a link in its place, JSON nested 100,000 deep, NaN, a field
of another type, a checksum removed, ...); :func:`random_damage` draws one at random,
with the byte-level mutations of tests/test_reliability_mutations.py among them.
``COMMANDS`` are the commands that read a run folder, each with what it gives (its
"results"): :func:`check_command` runs one on a damaged copy in this process and asserts
the property of docs/reliability.md: one ``apl: error:`` line naming the damaged file,
exit code 2, no file of the run changed and nothing written; or results equal to the
untouched run's.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from reliability_support import apl_here

from apl.runfiles import limit

Rng = np.random.Generator

#: a run folder's files that the commands read, relative to the folder
CONFIG, CHECKPOINT, METRICS = "config.json", "checkpoint.json", "metrics.jsonl"
BUILD, LOCK, PLUGINS = "build.json", ".apl.lock", "plugins.json"
DOMAIN, SNAPSHOT, ANSWERS = (
    "learned/domain.pddl",
    "snapshots/Covers_ep0001.npz",
    "human_answers.jsonl",
)
DEEP = b"[" * 100_000 + b"]" * 100_000


# --- damage -------------------------------------------------------------------------------


def _write(run: Path, name: str, data: bytes) -> None:
    path = run / name
    if path.is_symlink() or path.is_file():
        path.unlink()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)


def _replace(run: Path, name: str, make: Callable[[Path], None]) -> None:
    path = run / name
    if path.is_symlink() or path.is_file():
        path.unlink()
    path.parent.mkdir(parents=True, exist_ok=True)
    make(path)


def _json_edit(name: str, edit: Callable[[Any], Any], rehash: bool = False) -> Damage:
    """A damage that edits ``name``'s JSON value; ``rehash``: the checkpoint's sha256 is
    made to match the edit, so that its fields' own checks are what refuses it."""

    def damage(run: Path) -> None:
        data = json.loads((run / name).read_bytes())
        data = edit(data)
        if rehash:
            data.pop("sha256", None)
            text = json.dumps(data, separators=(",", ":"))
            data["sha256"] = hashlib.sha256(text.encode()).hexdigest()
        _write(run, name, json.dumps(data, separators=(",", ":")).encode())

    return damage


def _set(*keys: str, value: Any) -> Callable[[Any], Any]:
    def edit(data: Any) -> Any:
        node = data
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value
        return data

    return edit


def _drop(*keys: str) -> Callable[[Any], Any]:
    def edit(data: Any) -> Any:
        node = data
        for key in keys[:-1]:
            node = node[key]
        del node[keys[-1]]
        return data

    return edit


def _line(number: int, edit: Callable[[bytes], bytes]) -> Damage:
    """A damage to line ``number`` of metrics.jsonl (-1: the last)."""

    def damage(run: Path) -> None:
        lines = (run / METRICS).read_bytes().splitlines()
        lines[number] = edit(lines[number])
        _write(run, METRICS, b"".join(line + b"\n" for line in lines))

    return damage


def _field(key: str, value: bytes) -> Callable[[bytes], bytes]:
    """A metrics line with ``key`` set to the JSON text ``value`` (NaN and Infinity too)."""

    def edit(line: bytes) -> bytes:
        data = json.loads(line)
        data[key] = "@@"
        return json.dumps(data).encode().replace(b'"@@"', value)

    return edit


def _fields_dropped(*keys: str) -> Callable[[bytes], bytes]:
    def edit(line: bytes) -> bytes:
        data = json.loads(line)
        for key in keys:
            del data[key]
        return json.dumps(data).encode()

    return edit


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _link_outside(content: bytes) -> Callable[[Path], None]:
    """A link from the run's file to a private file beside the run folder."""

    def make(path: Path) -> None:
        run = next(p for p in path.parents if (p / CONFIG).exists() or p.name == "run")
        private = run.parent / f"private-{path.name}"
        private.write_bytes(content)
        private.chmod(0o600)
        path.symlink_to(private)

    return make


def _too_large(path: Path) -> None:
    """A sparse file one byte over the cap of its kind (nothing is written to disk)."""
    with path.open("wb") as handle:
        handle.truncate(limit(path) + 1)


def _pickled_snapshot(run: Path) -> None:
    arrays = dict(np.load(run / SNAPSHOT))
    arrays["mean"] = np.array([{"a": 1}], dtype=object)
    path = run / SNAPSHOT
    path.unlink()
    with path.open("wb") as handle:
        np.savez(handle, **arrays)


def _snapshot_edit(edit: Callable[[dict[str, np.ndarray]], object]) -> Damage:
    def damage(run: Path) -> None:
        arrays = dict(np.load(run / SNAPSHOT))
        edit(arrays)
        path = run / SNAPSHOT
        path.unlink()
        with path.open("wb") as handle:
            np.savez_compressed(handle, **arrays)

    return damage


Damage = Callable[[Path], None]


def _generic(name: str) -> dict[str, Damage]:
    """What may happen to any file: cut short, emptied, not UTF-8, a folder, a FIFO, a
    link (to a private file, or dangling), larger than its cap."""

    def truncated(run: Path) -> None:
        data = (run / name).read_bytes()
        _write(run, name, data[: len(data) // 2])

    def not_utf8(run: Path) -> None:
        _write(run, name, b"\xff\xfe" + (run / name).read_bytes())

    def link(run: Path) -> None:
        _replace(run, name, _link_outside(b"-----BEGIN OPENSSH PRIVATE KEY-----\n"))

    def same_content_link(run: Path) -> None:
        _replace(run, name, _link_outside((run / name).read_bytes()))

    return {
        "truncated": truncated,
        "empty": lambda run: _write(run, name, b""),
        "not UTF-8": not_utf8,
        "a folder": lambda run: _replace(run, name, lambda p: p.mkdir()),
        "a FIFO": lambda run: _replace(run, name, _fifo),
        "a link to a private file": link,
        "a link to a copy of itself": same_content_link,
        "a dangling link": lambda run: _replace(
            run, name, lambda p: p.symlink_to(p.parent / "gone")
        ),
        "too large": lambda run: _replace(run, name, _too_large),
    }


def _json_kinds(name: str) -> dict[str, Damage]:
    """What may happen to a JSON file: nesting past any decoder's stack, a number."""
    return {
        "nested 100,000 deep": lambda run: _write(run, name, DEEP),
        "nested 100 deep": lambda run: _write(run, name, b"[" * 100 + b"]" * 100),
        "a number": lambda run: _write(run, name, b"5"),
        "garbled": lambda run: _write(run, name, b"{|" + (run / name).read_bytes()[2:]),
    }


DAMAGES: dict[tuple[str, str], Damage] = {}
for _name in (CONFIG, CHECKPOINT, METRICS, BUILD, DOMAIN, SNAPSHOT):
    DAMAGES.update({(_name, kind): damage for kind, damage in _generic(_name).items()})
for _name in (CONFIG, CHECKPOINT, BUILD):
    DAMAGES.update({(_name, kind): damage for kind, damage in _json_kinds(_name).items()})
DAMAGES.update({
    (CONFIG, "NaN timeout"): lambda run: _write(
        run, CONFIG, (run / CONFIG).read_bytes().replace(b'"timeout": 2.0', b'"timeout": NaN')
    ),
    (CONFIG, "infinite timeout"): lambda run: _write(
        run, CONFIG, (run / CONFIG).read_bytes().replace(b'"timeout": 2.0', b'"timeout": 1e999')
    ),
    (CONFIG, "a seed changed since the checkpoint"): _json_edit(
        CONFIG, _set("seed", value=10**30)
    ),
    (CONFIG, "transitions as text"): _json_edit(CONFIG, _set("transitions", value="12")),
    (CONFIG, "a list"): lambda run: _write(run, CONFIG, b"[]"),
    (CHECKPOINT, "sha256 removed"): _json_edit(CHECKPOINT, _drop("sha256")),
    (CHECKPOINT, "sha256 removed, metrics_lines 1"): _json_edit(
        CHECKPOINT, lambda d: _set("progress", "metrics_lines", value=1)(_drop("sha256")(d))
    ),
    (CHECKPOINT, "config_sha256 removed"): _json_edit(
        CHECKPOINT, _drop("config_sha256"), rehash=True
    ),
    (CHECKPOINT, "done 'yes'"): _json_edit(
        CHECKPOINT, _set("progress", "done", value="yes"), rehash=True
    ),
    (CHECKPOINT, "negative metrics_lines"): _json_edit(
        CHECKPOINT, _set("progress", "metrics_lines", value=-2), rehash=True
    ),
    (CHECKPOINT, "more lines counted than written"): _json_edit(
        CHECKPOINT, _set("progress", "metrics_lines", value=99), rehash=True
    ),
    (CHECKPOINT, "NaN elapsed_s"): lambda run: _write(
        run, CHECKPOINT, re_hashed_nan((run / CHECKPOINT).read_bytes())
    ),
    (CHECKPOINT, "version 2"): _json_edit(CHECKPOINT, _set("version", value=2), rehash=True),
    (METRICS, "a line that is 5"): _line(1, lambda line: b"5"),
    (METRICS, "elapsed_s [1]"): _line(-1, _field("elapsed_s", b"[1]")),
    (METRICS, "eval_s {}"): _line(0, _field("eval_s", b"{}")),
    (METRICS, "solved NaN"): _line(-1, _field("solved", b"NaN")),
    (METRICS, "solved Infinity"): _line(-1, _field("solved", b"Infinity")),
    (METRICS, "eval_s 1e999"): _line(-1, _field("eval_s", b"1e999")),
    (METRICS, "solved as text"): _line(-1, _field("solved", b'"3"')),
    (METRICS, "more solved than tasks"): _line(-1, _field("solved", b"4")),
    (METRICS, "solved missing"): _line(-1, _fields_dropped("solved")),
    (METRICS, "a line nested 100,000 deep"): _line(1, lambda line: DEEP),
    (METRICS, "a line not UTF-8"): _line(1, lambda line: line[:-3] + b"\xff}"),
    (METRICS, "a line cut short"): _line(1, lambda line: line[:20]),
    (BUILD, "resumed 5"): _json_edit(BUILD, _set("resumed", value=5)),
    (BUILD, "commit 7"): _json_edit(BUILD, _set("commit", value=7)),
    (LOCK, "a folder"): lambda run: _replace(run, LOCK, lambda p: p.mkdir()),
    (LOCK, "a FIFO"): lambda run: _replace(run, LOCK, _fifo),
    (LOCK, "a link to a private file"): lambda run: _replace(
        run, LOCK, _link_outside(b"private\n")
    ),
    (DOMAIN, "garbled"): lambda run: _write(run, DOMAIN, b"(define (domain"),
    (DOMAIN, "an unknown predicate"): lambda run: _write(
        run, DOMAIN, (run / DOMAIN).read_bytes().replace(b"(Holding ", b"(Holdin ")
    ),
    (SNAPSHOT, "an object array"): _pickled_snapshot,
    (SNAPSHOT, "garbled"): lambda run: _write(run, SNAPSHOT, b"PK\x03\x04 not a zip"),
    (SNAPSHOT, "mean missing"): _snapshot_edit(lambda a: a.pop("mean")),
    (SNAPSHOT, "points of another shape"): _snapshot_edit(
        lambda a: a.update(points=np.zeros((3, 3)))
    ),
    (SNAPSHOT, "NaN in mean"): _snapshot_edit(lambda a: a["mean"].__setitem__((0, 0), np.nan)),
    (PLUGINS, "nested 100,000 deep"): lambda run: _write(run, PLUGINS, DEEP),
    (PLUGINS, "a FIFO"): lambda run: _replace(run, PLUGINS, _fifo),
})  # fmt: skip


def re_hashed_nan(data: bytes) -> bytes:
    """A checkpoint whose elapsed_s is NaN, its sha256 made to match (as Python's json
    would hash it)."""
    value = json.loads(data)
    value.pop("sha256")
    value["progress"]["elapsed_s"] = float("nan")
    value["sha256"] = hashlib.sha256(json.dumps(value, separators=(",", ":")).encode()).hexdigest()
    return json.dumps(value, separators=(",", ":")).encode()


#: human_answers.jsonl is read only by a run whose expert is a person: its damages are
#: tried on a copy made a human-expert run (:func:`as_human_run`)
HUMAN_DAMAGES: dict[str, bytes] = {
    "a line that is 5": b"5\n",
    "a line without its label": b'{"state": "ab", "atom": "Covers(b0, t0)"}\n',
    "a line nested 100,000 deep": DEEP + b"\n",
    "a label of 2": b'{"state": "ab", "atom": "Covers(b0, t0)", "label": 2}\n',
}


def as_human_run(run: Path) -> None:
    """Make the run in ``run`` one whose expert is a person (its checkpoint re-made with
    that config's digest), with one recorded answer."""
    from apl.checkpoint import config_digest

    config = json.loads((run / CONFIG).read_text())
    config["expert"] = "human"
    (run / CONFIG).write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")
    _json_edit(CHECKPOINT, _set("config_sha256", value=config_digest(config)), rehash=True)(run)
    (run / ANSWERS).write_text('{"state": "ab", "atom": "Covers(b0, t0)", "label": true}\n')


# --- the commands -------------------------------------------------------------------------


def _no_seconds(value: Any) -> Any:
    """A JSON value without the fields that hold seconds (they differ run to run)."""
    if isinstance(value, dict):
        return {
            k: _no_seconds(v) for k, v in value.items() if k not in ("seconds", "median_task_s")
        }
    if isinstance(value, list):
        return [_no_seconds(v) for v in value]
    return value


def _tree(folder: Path) -> dict[str, Any]:
    """Everything under ``folder``: each file's bytes, each link's target, each other
    entry's kind (a FIFO is never opened); nothing followed."""
    found: dict[str, Any] = {}
    if not folder.exists():
        return found
    for path in sorted(folder.rglob("*")):
        mode = os.lstat(path).st_mode
        key = str(path.relative_to(folder))
        if stat.S_ISLNK(mode):
            found[key] = ("link", os.readlink(path))
        elif stat.S_ISREG(mode):
            found[key] = (
                path.read_bytes() if os.lstat(path).st_size < 2**24 else os.lstat(path).st_size
            )
        else:
            found[key] = ("dir" if stat.S_ISDIR(mode) else "other", stat.S_IFMT(mode))
    return found


def _cell(results: Path) -> dict[str, Any]:
    """What ``apl results add`` wrote: each file of the cell, summary.json without the
    time it was added, snapshots as their arrays (an npz holds the time it was zipped)."""
    cells = [p.parent for p in results.rglob("summary.json")]
    if len(cells) != 1:
        return {"cells": len(cells)}
    cell = cells[0]
    found: dict[str, Any] = {"cell": str(cell.relative_to(results))}
    for path in sorted(p for p in cell.rglob("*") if p.is_file()):
        key = str(path.relative_to(cell))
        if path.suffix == ".npz":
            with np.load(path) as arrays:
                found[key] = {k: arrays[k].tolist() for k in arrays.files}
        elif path.name == "summary.json":
            found[key] = {k: v for k, v in json.loads(path.read_bytes()).items() if k != "added"}
        else:
            found[key] = path.read_bytes()
    return found


@dataclass(frozen=True)
class Command:
    """A command that reads a run folder: its arguments, and what it gives."""

    args: Callable[[Path, Path], list[str | Path]]
    #: (run, scratch folder, stdout) -> the results compared with the untouched run's
    results: Callable[[Path, Path, str], Any]
    #: the run folder's files it reads (beyond the folder's layout, which all check)
    reads: frozenset[str]


def _stdout_json(run: Path, out: Path, stdout: str) -> Any:
    return _no_seconds({k: v for k, v in json.loads(stdout).items() if k != "run"})


def _report(run: Path, out: Path, stdout: str) -> Any:
    return {
        name: (out / "report" / name).read_text().replace(str(run), "RUN")
        for name in ("summary.md", "runs.csv", "covers.csv", "query_percentages.csv")
    }


COMMANDS: dict[str, Command] = {
    "resume": Command(
        lambda run, out: ["learn", "--resume", run, "--json"],
        _stdout_json,
        frozenset({CONFIG, CHECKPOINT, METRICS, BUILD, PLUGINS, ANSWERS}),
    ),
    "plan --run": Command(
        lambda run, out: ["plan", "--run", run, "--tasks", "1", "--json"],
        _stdout_json,
        frozenset({CONFIG, CHECKPOINT, PLUGINS, ANSWERS}),
    ),
    "results add": Command(
        lambda run, out: ["results", "add", run, "--results", out / "results"],
        lambda run, out, stdout: _cell(out / "results"),
        frozenset({CONFIG, CHECKPOINT, METRICS, BUILD, DOMAIN, SNAPSHOT}),
    ),
    "report": Command(
        lambda run, out: ["report", run, "--out", out / "report"],
        _report,
        frozenset({CONFIG, CHECKPOINT, METRICS, DOMAIN, SNAPSHOT}),
    ),
    "pddl --run": Command(
        lambda run, out: ["pddl", "--run", run],
        lambda run, out, stdout: stdout,
        frozenset({CONFIG, CHECKPOINT, DOMAIN}),
    ),
}
#: the damages a command that does not read the file still meets: the folder's layout
LAYOUT_KINDS = frozenset({"a folder", "a FIFO", "a link to a private file", "a dangling link",
                          "a link to a copy of itself"})  # fmt: skip


def reads(command: str, name: str, kind: str) -> bool:
    """Whether ``command`` meets damage ``kind`` of file ``name``: it reads the file, or
    the damage is to the folder's layout, which every command checks first."""
    return name in COMMANDS[command].reads or name == LOCK or kind in LAYOUT_KINDS


def run_command(command: str, run: Path, out: Path) -> tuple[int, str, Any]:
    """(exit code, stderr, results) of ``command`` on ``run``, in this process."""
    spec = COMMANDS[command]
    done = apl_here(*spec.args(run, out))
    results = spec.results(run, out, done.stdout) if done.returncode == 0 else None
    return done.returncode, done.stderr, results


#: the fields of a cell's summary.json that repeat the run's build.json
_BUILD_FIELDS = ("commit", "commit_dirty", "commit_source", "builds", "platforms")


def _comparable(command: str, results: Any, kept: str | None) -> Any:
    """``results`` without what the damaged file ``kept`` passes through as it is: the
    file itself (results add copies it, pddl --run prints it), and for metrics.jsonl and
    build.json, which no checksum covers, what is read from them (a digit changed in a
    line that stays a metrics record is that run's record, the summary and report repeat
    it; a build record without its platform is one from before platforms)."""
    if kept is None:
        return results
    if command == "pddl --run" and kept == DOMAIN:
        return None
    if command == "results add" and isinstance(results, dict):
        dropped = {kept, "summary.json"} if kept == METRICS else {kept}
        found = {k: v for k, v in results.items() if k not in dropped}
        if kept == BUILD and isinstance(found.get("summary.json"), dict):  # its record, as is
            found["summary.json"] = {
                k: v for k, v in found["summary.json"].items() if k not in _BUILD_FIELDS
            }
        return found
    if kept == METRICS and command in ("resume", "report"):
        return None
    return results


def check_command(
    command: str,
    run: Path,
    out: Path,
    damaged: Path,
    untouched: Any,
    where: str,
    kept: str | None = None,
) -> str:
    """Run ``command`` on the damaged ``run`` and assert: refused in one line naming the
    file ``damaged``, exit code 2, the run folder as it was and nothing written; or
    results equal to ``untouched`` (but for what the damaged file ``kept``, relative to
    the run, passes through: :func:`_comparable`; None: nothing). Returns ``"refused"``
    or ``"equal"``."""
    before = _tree(run)
    code, stderr, results = run_command(command, run, out)
    if code == 0:
        same = _comparable(command, results, kept) == _comparable(command, untouched, kept)
        assert same, f"{where}: {command} gave other results"
        return "equal"
    lines = stderr.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("apl: error: "), (
        where,
        code,
        stderr[-3000:],
    )
    assert str(damaged) in lines[0], (where, lines[0])
    after = _tree(run)
    for name in (LOCK, "log.txt"):  # the lock's and log's own checks: test_reliability_ownership
        if isinstance(before.get(name, b""), bytes) and isinstance(after.get(name, b""), bytes):
            before.pop(name, None)
            after.pop(name, None)
    assert after == before, f"{where}: the refusal changed the run's files"
    assert not any(p.is_file() for p in out.rglob("*")), f"{where}: the refusal wrote {out}"
    return "refused"


def copy_run(finished: Path, to: Path) -> Path:
    """A copy of the finished run (links copied as links)."""
    return Path(shutil.copytree(finished, to, symlinks=True))
