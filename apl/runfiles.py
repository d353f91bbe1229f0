"""Reading a run folder's files: one validation shared by every command that reads them.

``apl learn --resume``, ``apl plan --run``, ``apl results add``, ``apl report`` and ``apl
pddl --run`` read a run folder that may come from a disk fault, a bad merge, a hand edit
or someone else. Each of its files is read here, and refused with one :class:`RunFileError`
line, ``FILE: what is wrong`` or ``FILE:LINE: FIELD: what is wrong``, when it is:

* not a regular file (a folder, a FIFO, a device) or a symbolic link: a run folder's
  files are its own, so a link to a private file is never read into a results cell, and a
  FIFO never blocks a command;
* larger than its cap (:data:`LIMITS`), read or not;
* not UTF-8 text, or not JSON; JSON nested deeper than :data:`MAX_DEPTH` (the decoder
  recurses, so this is checked before anything walks the value), or holding ``NaN``,
  ``Infinity`` or a number too large for a float: apl writes none of them;
* a value whose fields a command uses with the wrong type or range (:func:`metrics_line`,
  :func:`whole`, :func:`seconds`).

Nothing here writes: a refusal leaves every file as it was.
"""

from __future__ import annotations

import json
import math
import os
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from apl.rundir import RunDir

#: how deep a run file's JSON may nest; apl's own nest at most 6 (a checkpoint's samplers)
MAX_DEPTH = 64
_MB = 2**20
#: the largest file of each kind read, in bytes (a long run's checkpoint is tens of MB)
LIMITS: dict[str, int] = {
    "checkpoint.json": 1024 * _MB,
    "metrics.jsonl": 256 * _MB,
    "human_answers.jsonl": 256 * _MB,
    ".npz": 64 * _MB,
}
#: the cap of any other file (config.json, build.json, plugins.json, summary.json, PDDL)
DEFAULT_LIMIT = 32 * _MB


NEWLINE = b"\n"


class RunFileError(ValueError):
    """A run folder's file that cannot be used; the message is one line naming the file."""


def limit(path: Path) -> int:
    """The cap on the size of ``path``, by its name."""
    return LIMITS.get(path.name, LIMITS.get(path.suffix, DEFAULT_LIMIT))


def describe_mode(mode: int) -> str:
    """What a file of ``mode`` is, for a message: "a folder", "a FIFO", "a device", ..."""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISLNK(mode):
        return "a symbolic link"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file"


def check_regular(path: Path) -> bool:
    """Whether ``path`` exists; refused unless it is a regular file, not a symbolic link."""
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return False
    except OSError as err:
        raise RunFileError(f"{path}: cannot read: {err.strerror or err}") from None
    if not stat.S_ISREG(mode):
        raise RunFileError(
            f"{path}: is {describe_mode(mode)}, not a file; a run folder's files are its own "
            "regular files"
        )
    return True


def read_bytes(path: Path, cap: int | None = None) -> bytes:
    """The bytes of the regular file ``path`` (never a link, a folder, a FIFO or a device),
    refused when larger than ``cap`` (default :func:`limit`)."""
    cap = limit(path) if cap is None else cap
    if not check_regular(path):
        raise RunFileError(f"{path}: is missing")
    flags = os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0)
    try:
        fd = os.open(path, flags)
    except OSError as err:  # replaced by a link or a FIFO since the check, or no permission
        raise RunFileError(f"{path}: cannot read: {err.strerror or err}") from None
    with os.fdopen(fd, "rb") as handle:
        info = os.fstat(handle.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise RunFileError(f"{path}: is {describe_mode(info.st_mode)}, not a file")
        if info.st_size > cap:
            raise RunFileError(
                f"{path}: {info.st_size} bytes, more than the {cap} a run's {path.name} may be"
            )
        data = handle.read(cap + 1)
    if len(data) > cap:
        raise RunFileError(f"{path}: more than the {cap} bytes a run's {path.name} may be")
    return data


def decode(data: bytes, where: str, lines: bool = True) -> str:
    """``data`` as UTF-8 text; refused naming the line of the first byte that is not
    (``lines`` False: ``data`` is one line, which ``where`` names)."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = f":{data[: err.start].count(NEWLINE) + 1}" if lines else ""
        raise RunFileError(
            f"{where}{line}: not UTF-8 text (byte 0x{data[err.start]:02x}, {err.reason})"
        ) from None


def read_text(path: Path, cap: int | None = None) -> str:
    """The regular file ``path`` as UTF-8 text (see :func:`read_bytes`)."""
    return decode(read_bytes(path, cap), str(path))


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number apl writes")


def parse_json(text: str, where: str) -> Any:
    """``text`` as JSON, refused in one line starting ``where`` when it is not JSON, nests
    deeper than :data:`MAX_DEPTH`, or holds NaN, an infinity or an overflowing number."""
    try:
        value = json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        line = f":{err.lineno}" if "\n" in text.rstrip("\r\n") else ""
        raise RunFileError(
            f"{where}{line}: not valid JSON: {err.msg} (column {err.colno})"
        ) from None
    except RecursionError:
        raise RunFileError(f"{where}: JSON nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as err:  # NaN, Infinity, an integer of more than 4300 digits
        raise RunFileError(f"{where}: not valid JSON: {err}") from None
    _check_value(value, where)
    return value


def _check_value(value: Any, where: str) -> None:
    """Refuse nesting deeper than MAX_DEPTH and non-finite floats, without recursion."""
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, float):
            if not math.isfinite(node):
                raise RunFileError(f"{where}: a number too large for a float ({node})")
        elif isinstance(node, dict | list):
            if depth >= MAX_DEPTH:
                raise RunFileError(f"{where}: JSON nested deeper than {MAX_DEPTH} levels")
            children = node.values() if isinstance(node, dict) else node
            stack.extend((child, depth + 1) for child in children)


def read_json(path: Path, cap: int | None = None) -> Any:
    """The regular file ``path`` as checked JSON (:func:`read_bytes`, :func:`parse_json`)."""
    return parse_json(read_text(path, cap), str(path))


def read_object(path: Path, what: str, cap: int | None = None) -> dict[str, Any]:
    """``path`` as a JSON object (``what`` names what it should hold, for the error)."""
    value = read_json(path, cap)
    if not isinstance(value, dict):
        raise RunFileError(f"{path}: expected a JSON object of {what}, got {_kind(value)}")
    return value


def jsonl(path: Path, data: bytes | None = None) -> Iterator[tuple[int, str]]:
    """(line number, line) of the JSON-lines file ``path`` (or its bytes ``data``), blank
    lines left out; each line is checked UTF-8."""
    raw = read_bytes(path) if data is None else data
    for number, line in enumerate(raw.splitlines(), start=1):
        if line.strip():
            yield number, decode(line, f"{path}:{number}", lines=False).rstrip("\r\n")


def _kind(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def whole(value: Any, where: str, field: str, minimum: int = 0) -> int:
    """``value`` when it is a whole number >= ``minimum`` (not a bool, not a float)."""
    if type(value) is not int or value < minimum:
        raise RunFileError(
            f"{where}: {field} must be a whole number >= {minimum}, got {json.dumps(value)}"
        )
    return value


def seconds(value: Any, where: str, field: str) -> float:
    """``value`` when it is a finite number of seconds >= 0."""
    if type(value) not in (int, float) or not 0 <= value < math.inf:
        raise RunFileError(f"{where}: {field} must be seconds >= 0, got {json.dumps(value)}")
    return float(value)


#: the whole-number fields of a metrics line, the first five required
METRIC_COUNTS = ("episode", "transitions", "query_cost", "tasks", "solved",
                 "effect_check_queries", "labelled_atoms", "operators", "planning_failures",
                 "execution_failures", "timeouts")  # fmt: skip
_REQUIRED = METRIC_COUNTS[:5]
#: the seconds fields of a metrics line (``wall_s``: the evaluation's, in older runs)
METRIC_SECONDS = ("eval_s", "elapsed_s", "wall_s")


def metrics_line(value: Any, where: str) -> dict[str, Any]:
    """One metrics.jsonl line (parsed), refused unless it is a metrics record: an object
    with the counts every reader uses, each field of its type and range, solved tasks no
    more than the tasks. ``where`` is ``FILE:LINE``."""
    if not isinstance(value, dict):
        raise RunFileError(f"{where}: not a metrics line: not a JSON object but {_kind(value)}")
    for key in METRIC_COUNTS:
        if key in value:
            whole(value[key], where, key)
    for key in _REQUIRED:
        if key not in value:
            raise RunFileError(f"{where}: {key} is missing")
    if value["solved"] > value["tasks"]:
        raise RunFileError(f"{where}: solved is {value['solved']}, more than tasks")
    for key in METRIC_SECONDS:
        if value.get(key) is not None:
            seconds(value[key], where, key)
    per = value.get("queries_per_predicate", {})
    if not isinstance(per, dict) or not all(type(n) is int and n >= 0 for n in per.values()):
        raise RunFileError(
            f"{where}: queries_per_predicate must map predicate names to whole numbers >= 0"
        )
    if not are_cost_points(value.get("query_cost_between", [])):
        raise RunFileError(
            f"{where}: query_cost_between must list [transitions, query cost] pairs of whole "
            "numbers >= 0"
        )
    return value


def are_cost_points(value: Any) -> bool:
    """Whether ``value`` is a list of [transitions, query cost] pairs of whole numbers >= 0
    (``Progress.query_cost_between``, and the metrics line that carries them)."""
    return isinstance(value, list) and all(
        isinstance(p, list) and len(p) == 2 and all(type(v) is int and v >= 0 for v in p)
        for p in value
    )


def read_metrics(path: Path, data: bytes | None = None) -> list[dict[str, Any]]:
    """Every line of metrics.jsonl ``path``, each checked by :func:`metrics_line`; empty
    when the file is absent."""
    if data is None and not check_regular(path):
        return []
    return [
        metrics_line(parse_json(line, f"{path}:{n}"), f"{path}:{n}")
        for n, line in jsonl(path, data)
    ]


def check_folder(run_dir: Path) -> None:
    """Refuse a run folder whose files (:class:`~apl.rundir.RunDir`'s layout) are there as
    anything but regular files, or whose ``learned/`` or ``snapshots/`` is a link or not a
    folder; before any command reads or writes one of them."""
    files = RunDir(run_dir)
    for folder in (files.learned_domain.parent, files.snapshots):
        try:
            mode = os.lstat(folder).st_mode
        except FileNotFoundError:
            continue
        except OSError as err:
            raise RunFileError(f"{folder}: cannot read: {err.strerror or err}") from None
        if not stat.S_ISDIR(mode):
            raise RunFileError(f"{folder}: is {describe_mode(mode)}, not a folder of the run's own")
    from apl.human import ANSWERS_FILE  # numpy: imported by every caller already

    named = (files.config, files.checkpoint, files.metrics, files.log, files.plugins,
             files.build, files.lock, files.learned_domain, run_dir / ANSWERS_FILE)  # fmt: skip
    for path in (*named, *files.snapshot_files()):
        check_regular(path)


def build_record(path: Path) -> dict[str, Any] | None:
    """build.json (:mod:`apl.provenance`) checked: None when absent, else an object whose
    commits are strings or null and whose ``resumed`` is a list of such objects."""
    if not check_regular(path):
        return None
    data = read_object(path, "build records")
    parts: list[tuple[str, Any]] = [("", data)]
    resumed = data.get("resumed", [])
    if not isinstance(resumed, list):
        raise RunFileError(f"{path}: resumed must be a list, got {_kind(resumed)}")
    parts += [(f"resumed[{i}].", part) for i, part in enumerate(resumed)]
    for prefix, part in parts:
        if not isinstance(part, dict):
            raise RunFileError(f"{path}: {prefix or 'resumed[]'} must be an object")
        for key in ("commit", "platform", "started", "at", "cpu"):
            if part.get(key) is not None and not isinstance(part[key], str):
                raise RunFileError(f"{path}: {prefix}{key} must be text, got {_kind(part[key])}")
        if part.get("dirty") is not None and not isinstance(part["dirty"], bool):
            raise RunFileError(f"{path}: {prefix}dirty must be true or false")
    return data
