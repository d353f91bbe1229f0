"""Random damage to a finished run's files: resumed as if untouched, or refused in one line.

One small run is made per module; then, with a seeded generator, each of its files that
apl reads back (config.json, checkpoint.json, metrics.jsonl) is damaged at random: cut
short, bytes overwritten, a JSON field given another type or sign, a key deleted. Each
damaged copy is resumed in this process exactly as ``apl learn --resume`` does (read the
config, build the parts, ``Run.resume``, ``Run.explore``). The property:

* it is refused with one of apl's own errors (what the ``apl`` command prints as one
  ``apl: error:`` line, exit code 2), on one line naming the damaged file, and no file of
  the run has changed; or
* it resumes to the untouched run's results: the same learned domain, the same bytes in
  every other file, and the same summary. The damaged file itself is kept as it is: a
  config key deleted where its default is the value it had, a metrics line whose damage
  leaves it a metrics record (a digit changed, a time field deleted: a record nothing
  reads back, whose last line the summary repeats).

The learned PDDL domain is damaged the same way and read back as ``--domain-file`` reads
it: operators, or a one-line PDDLError naming the file. A few damaged copies also go
through the real ``apl`` commands. ``MUTATIONS`` sets how many per file (the default run
does 500 in all); raise it by hand for a longer search.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reliability_support import apl, apl_here, learn_in_process, one_line_error
from run_file_damage import (
    BUILD,
    CHECKPOINT,
    COMMANDS,
    CONFIG,
    DAMAGES,
    DOMAIN,
    METRICS,
    SNAPSHOT,
    check_command,
    copy_run,
    run_command,
)

from apl.checkpoint import CheckpointError
from apl.config import ConfigError
from apl.domains.pickplace1d import PickPlace1D
from apl.loop import Run, RunError, build_run
from apl.pddl.reader import PDDLError, read_domain_file
from apl.registry import PluginError, Registry
from apl.runfiles import RunFileError

#: damaged copies per file
MUTATIONS = {"config.json": 130, "checkpoint.json": 150, "metrics.jsonl": 110, "domain.pddl": 110}
#: the files a resume reads (the others it neither reads nor needs)
READ_BACK = ("config.json", "checkpoint.json", "metrics.jsonl")
#: the errors the ``apl`` command turns into one line and exit code 2
REFUSALS = (RunError, CheckpointError, ConfigError, PluginError, RunFileError)

Rng = np.random.Generator


# --- the mutations ------------------------------------------------------------------------


def _truncate(data: bytes, rng: Rng) -> bytes:
    return data[: int(rng.integers(0, len(data)))]


def _overwrite(data: bytes, rng: Rng) -> bytes:
    out = bytearray(data)
    for at in rng.integers(0, len(data), size=int(rng.integers(1, 4))):
        out[at] = (out[at] + int(rng.integers(1, 256))) % 256  # never the byte it was
    return bytes(out)


def _containers(node: Any, path: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """The paths of every non-empty object and list in a JSON value."""
    found = [path] if isinstance(node, dict | list) and node else []
    children = (
        node.items()
        if isinstance(node, dict)
        else enumerate(node)
        if isinstance(node, list)
        else []
    )
    for key, child in children:
        found += _containers(child, (*path, key))
    return found


def _at(node: Any, path: tuple[Any, ...]) -> Any:
    for key in path:
        node = node[key]
    return node


def _retyped(value: Any, rng: Rng) -> Any:
    """``value`` with another type or sign."""
    if isinstance(value, bool):
        return [int(value), str(value).lower(), None][int(rng.integers(3))]
    if isinstance(value, int | float):
        return [-value - 1, str(value), float(value) + 0.5, None, [value]][int(rng.integers(5))]
    return [None, 7, -1, True, "x", {}][int(rng.integers(6))]


def _edit_json(value: Any, rng: Rng, delete: bool) -> Any:
    """``value`` with one field deleted, or one field retyped, anywhere in it."""
    containers = _containers(value)
    if not containers:
        return _retyped(value, rng)
    container = _at(value, containers[int(rng.integers(len(containers)))])
    keys = list(container) if isinstance(container, dict) else list(range(len(container)))
    key = keys[int(rng.integers(len(keys)))]
    if delete:
        del container[key]
    else:
        container[key] = _retyped(container[key], rng)
    return value


def _json_mutation(delete: bool) -> Callable[[str, bytes, Rng], bytes]:
    def mutate(name: str, data: bytes, rng: Rng) -> bytes:
        if name == "metrics.jsonl":  # one line of it
            lines = data.splitlines(keepends=True)
            at = int(rng.integers(len(lines)))
            lines[at] = json.dumps(_edit_json(json.loads(lines[at]), rng, delete)).encode() + b"\n"
            return b"".join(lines)
        value = _edit_json(json.loads(data), rng, delete)
        compact = name == "checkpoint.json"
        text = json.dumps(value, separators=(",", ":")) if compact else json.dumps(value, indent=2)
        return text.encode()

    return mutate


MUTATORS: dict[str, Callable[[str, bytes, Rng], bytes]] = {
    "truncate": lambda name, data, rng: _truncate(data, rng),
    "overwrite": lambda name, data, rng: _overwrite(data, rng),
    "retype": _json_mutation(delete=False),
    "delete": _json_mutation(delete=True),
}


def _mutations(name: str, data: bytes, count: int, seed: int) -> list[tuple[str, bytes]]:
    """``count`` (mutator, damaged bytes) pairs for the file ``name``, each differing from it."""
    rng = np.random.default_rng(seed)
    kinds = list(MUTATORS) if name != "domain.pddl" else ["truncate", "overwrite"]
    found: list[tuple[str, bytes]] = []
    while len(found) < count:
        kind = kinds[int(rng.integers(len(kinds)))]
        damaged = MUTATORS[kind](name, data, rng)
        if damaged != data:
            found.append((kind, damaged))
    return found


# --- resuming -----------------------------------------------------------------------------


#: what the command makes before it reads anything: the run folder's lock (it stays, by
#: design: tests/test_runlock.py) and the log it appends to (a run made in-process has none)
_MADE_BY_THE_COMMAND = {".apl.lock", "log.txt"}
#: and build.json, which a resume that succeeds stamps with its build and the time of day
_NOT_COMPARED = _MADE_BY_THE_COMMAND | {"build.json"}


def _files(run_dir: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(run_dir)): p.read_bytes()
        for p in run_dir.rglob("*")
        if p.is_file() and p.name not in _NOT_COMPARED
    }


def _resume(run_dir: Path, registry: Registry) -> dict[str, Any]:
    """What ``apl learn --resume RUN`` does, in this process; the results it gives."""
    config, parts = build_run(run_dir, registry)
    run = Run(config, run_dir, parts)
    run.resume()
    run.explore()  # a finished run: nothing left to do
    summary = {k: v for k, v in run.summary().items() if k != "run"}
    domain = parts.learner.planner(parts.task_planner, parts.bilevel).domain_text
    return {"summary": summary, "domain": domain, "files": _files(run_dir)}


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("mutations") / "run"
    learn_in_process(path)
    return path


@pytest.fixture(scope="module")
def untouched(finished_run: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The results a resume of an undamaged copy gives (the files it reads, alone)."""
    copy = tmp_path_factory.mktemp("untouched")
    for name in READ_BACK:
        shutil.copy(finished_run / name, copy / name)
    return _resume(copy, Registry.discover(use_env=False))


@pytest.mark.parametrize("name", READ_BACK)
@pytest.mark.slow  # the 500 mutations: about 100 s of CPU; CI runs the slow tier too
def test_a_damaged_run_file_resumes_as_untouched_or_is_refused_in_one_line(
    finished_run: Path, untouched: dict[str, Any], tmp_path: Path, name: str
) -> None:
    registry = Registry.discover(use_env=False)
    original = (finished_run / name).read_bytes()
    outcomes: dict[str, int] = {}
    for i, (kind, damaged) in enumerate(_mutations(name, original, MUTATIONS[name], seed=16)):
        run_dir = tmp_path / f"m{i}"
        run_dir.mkdir()
        for other in READ_BACK:
            (run_dir / other).write_bytes(damaged if other == name else untouched["files"][other])
        before = _files(run_dir)
        where = f"{kind} #{i} of {name}"
        try:
            result = _resume(run_dir, registry)
        except REFUSALS as err:
            message = str(err)
            assert "\n" not in message and str(run_dir / name) in message, (where, message)
            assert _files(run_dir) == before, f"{where}: the refusal changed the run's files"
            outcomes[f"{kind} refused"] = outcomes.get(f"{kind} refused", 0) + 1
            continue
        # the damaged file is the user's to keep (a metrics record nothing reads back, a
        # config key left at its default): all else must be the untouched run's
        others = {k: v for k, v in result["files"].items() if k != name}
        assert others == {k: v for k, v in untouched["files"].items() if k != name}, where
        assert result["domain"] == untouched["domain"], where
        if name != "metrics.jsonl":
            assert result["summary"] == untouched["summary"], where
        outcomes[f"{kind} resumed"] = outcomes.get(f"{kind} resumed", 0) + 1
        shutil.rmtree(run_dir)
    print(name, dict(sorted(outcomes.items())))


@pytest.mark.slow  # the 500 mutations: about 100 s of CPU; CI runs the slow tier too
def test_a_damaged_domain_file_reads_or_is_refused_in_one_line(
    finished_run: Path, tmp_path: Path
) -> None:
    """As ``apl plan --run RUN --domain-file FILE`` reads FILE (an edit may be valid)."""
    domain = PickPlace1D()
    original = (finished_run / "learned" / "domain.pddl").read_bytes()
    path = tmp_path / "domain.pddl"
    read = refused = 0
    for kind, damaged in _mutations("domain.pddl", original, MUTATIONS["domain.pddl"], seed=16):
        path.write_bytes(damaged)
        try:
            read_domain_file(
                path,
                types=domain.types,
                predicates=domain.predicates,
                controllers=domain.controllers,
            )
            read += 1
        except PDDLError as err:
            assert "\n" not in str(err) and str(err).startswith(f"{path}"), (kind, str(err))
            refused += 1
    print(f"domain.pddl: {read} read, {refused} refused")


def test_the_apl_commands_refuse_damaged_copies_in_one_line(
    finished_run: Path, tmp_path: Path
) -> None:
    """Damage that is always refused, through the real commands: one line, exit code 2,
    nothing changed; once in a process of its own (no traceback, no other output)."""
    checkpoint = (finished_run / "checkpoint.json").read_bytes()
    cases = {
        "checkpoint.json": [checkpoint[: len(checkpoint) // 2], checkpoint.replace(b"0", b"1", 1)],
        "config.json": [b"|" + (finished_run / "config.json").read_bytes()[1:], b"[]"],
    }
    for name, damages in cases.items():
        for i, damaged in enumerate(damages):
            run_dir = Path(shutil.copytree(finished_run, tmp_path / f"{name}-{i}"))
            (run_dir / name).write_bytes(damaged)
            before = _files(run_dir)
            for args in (
                ["learn", "--resume", run_dir],
                ["plan", "--run", run_dir, "--tasks", "1"],
            ):
                error = one_line_error(apl_here(*args))
                assert str(run_dir / name) in error, error
            assert _files(run_dir) == before
    run_dir = Path(shutil.copytree(finished_run, tmp_path / "process"))
    (run_dir / "checkpoint.json").write_bytes(cases["checkpoint.json"][1])
    before = _files(run_dir)
    error = one_line_error(apl("learn", "--resume", run_dir))
    assert str(run_dir / "checkpoint.json") in error and _files(run_dir) == before


# --- random damage x the five commands that read run folders ------------------------------

#: random (file, damage, command) draws per run of the test below
COMMAND_MUTATIONS = 520
#: the files damaged, each with the byte-level mutators that apply to it
DAMAGED_FILES = {
    CONFIG: ("truncate", "overwrite", "retype", "delete"),
    CHECKPOINT: ("truncate", "overwrite", "retype", "delete"),
    METRICS: ("truncate", "overwrite", "retype", "delete"),
    BUILD: ("truncate", "overwrite", "retype", "delete"),
    DOMAIN: ("truncate", "overwrite"),
    SNAPSHOT: ("truncate", "overwrite"),
}


@pytest.mark.slow  # 520 commands: about 4 minutes of CPU; CI runs the slow tier too
def test_random_damage_through_every_command_is_refused_in_one_line_or_harmless(
    finished_run: Path, tmp_path: Path
) -> None:
    """Seeded random damage to one file of a finished run (a byte-level mutation above, or
    a kind of damage of tests/run_file_damage.py: a folder, a FIFO or a link in its place,
    deep nesting, NaN, a checksum removed, ...), then one of the five commands that read
    run folders, in this process: refused with one line naming the file, exit code 2, no
    file changed and nothing written, or the untouched run's results."""
    untouched = {}
    for command in COMMANDS:
        run = copy_run(finished_run, tmp_path / "untouched" / command.replace(" ", "-") / "run")
        code, stderr, untouched[command] = run_command(command, run, run.parent / "out")
        assert code == 0, (command, stderr[-2000:])
    rng = np.random.default_rng(47)
    names, commands = list(DAMAGED_FILES), list(COMMANDS)
    outcomes: dict[str, int] = {}
    for i in range(COMMAND_MUTATIONS):
        name = names[int(rng.integers(len(names)))]
        command = commands[int(rng.integers(len(commands)))]
        kinds = [*DAMAGED_FILES[name], *(kind for file, kind in DAMAGES if file == name)]
        kind = kinds[int(rng.integers(len(kinds)))]
        case = tmp_path / f"c{i}"
        run = copy_run(finished_run, case / "run")
        if kind in MUTATORS:
            original = (run / name).read_bytes()
            damaged = original
            while damaged == original:
                damaged = MUTATORS[kind](Path(name).name, original, rng)
            (run / name).write_bytes(damaged)
        else:
            DAMAGES[(name, kind)](run)
        where = f"#{i}: {kind} of {name}, {command}"
        outcome = check_command(
            command, run, case / "out", run / name, untouched[command], where, kept=name
        )
        key = f"{command}: {outcome}"
        outcomes[key] = outcomes.get(key, 0) + 1
        shutil.rmtree(case)
    print(dict(sorted(outcomes.items())))
    assert sum(outcomes.values()) == COMMAND_MUTATIONS
