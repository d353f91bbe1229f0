"""Planners that misbehave, end to end: through ``apl plan`` and ``apl learn``.

tests/test_planners.py runs the ``command`` planner itself against real misbehaving
binaries (one crashes, one hangs with a child process, one writes garbage, one exceeds
its memory cap, one has shell syntax in its path). These tests put such planners (and one
that segfaults, one that names an action no operator has) behind the whole command, with
its memory cap given as ``--planner-memory``: every task still ends, as a planning failure
whose reason names what the planner did; no planner process outlives the command; and the
command (an evaluation, or a whole learning run) goes on to its end with exit code 0.
"""

from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import psutil
import pytest
from reliability_support import ENSEMBLE_OPTIONS, apl_here, fast_toml, metrics

from tests.test_planners import wait_dead

#: a planner that misbehaves as its first argument says, and records its processes' pids
PLANNER = """\
import os, signal, subprocess, sys, time

mode, folder, domain, problem, plan = sys.argv[1:6]
if mode == "cycle":  # each call misbehaves differently, in turn
    count = len(os.listdir(folder))
    mode = ["crash", "hang", "garbage", "unknown", "segfault", "memory"][count % 6]
pids = [os.getpid()]
if mode == "hang":
    pids.append(subprocess.Popen(["sleep", "1000"]).pid)
with open(os.path.join(folder, f"{time.monotonic_ns()}-{mode}"), "w") as record:
    record.write(" ".join(map(str, pids)))
if mode == "crash":
    print("bad things happened", file=sys.stderr)
    sys.exit(3)
if mode == "segfault":
    os.kill(os.getpid(), signal.SIGSEGV)
if mode == "hang":
    time.sleep(1000)
if mode == "memory":
    hog = bytearray(4 * 1024**3)
if mode == "garbage":
    open(plan, "w").write("(pick rob b0)\\nI am not an action\\n")
if mode == "unknown":
    open(plan, "w").write("(teleport rob b0)\\n")
"""

#: mode -> what each task's failure reason must say
REASONS = {
    "crash": ["error", "exited with code 3", "bad things happened"],
    "segfault": ["error", "killed by SIGSEGV"],
    "hang": ["timeout", "killed after"],
    "garbage": ["error", "line 2 is not an action", "I am not an action"],
    "unknown": ["unusable step '(teleport rob b0)'"],
    "memory": ["error", "exited with code 1", "MemoryError"],
}


def _command(tmp_path: Path, mode: str) -> tuple[str, Path]:
    """The ``--planner-command`` template for ``mode``, and the folder of its records."""
    script, records = tmp_path / "planner.py", tmp_path / "records"
    script.write_text(PLANNER)
    records.mkdir()
    argv = [sys.executable, str(script), mode, str(records)]
    return shlex.join(argv) + " {domain} {problem} {plan}", records


def _assert_no_planner_left(records: Path) -> int:
    """Every process a planner call recorded is gone (a killed one may take a moment to be
    reaped), and this process has no children; returns how many processes there were."""
    pids = [int(p) for record in records.iterdir() for p in record.read_text().split()]
    assert not wait_dead(set(pids))  # a SIGKILLed process is reaped late on a busy machine
    assert not psutil.Process().children(recursive=True)
    return len(pids)


@pytest.mark.parametrize("mode", list(REASONS))
def test_apl_plan_counts_each_task_as_a_planning_failure_with_the_reason(
    tmp_path: Path, mode: str
) -> None:
    command, records = _command(tmp_path, mode)
    result = apl_here(
        "plan", "--oracle", "--tasks", "3", "--timeout", "1", "--json", "--out", tmp_path / "out",
        "--planner", "command", "--planner-command", command, "--planner-memory", "256",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert (report["tasks"], report["planning_failures"], report["solved"]) == (3, 3, 0)
    outcomes = json.loads((tmp_path / "out" / "results.json").read_text())["outcomes"]
    for outcome in outcomes:
        assert outcome["failure"] == "planning"
        assert all(part in outcome["reason"] for part in REASONS[mode]), outcome["reason"]
    assert len(list(records.iterdir())) == 3  # one call per task: a failed call ends the task
    _assert_no_planner_left(records)


#: a planner named by a relative path, as the program or as an argument of one
RELATIVE = {
    "program": "./crash.sh {domain} {problem} {plan}",
    "argument": "{python} ./planner.py crash ./records {domain} {problem} {plan}",
}


@pytest.mark.parametrize("template", list(RELATIVE.values()), ids=list(RELATIVE))
def test_a_relative_planner_path_is_taken_from_the_current_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, template: str
) -> None:
    """Not from the temporary folder the planner runs in (where ./crash.sh is no file)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "crash.sh").write_text("#!/bin/sh\necho bad things happened >&2\nexit 3\n")
    (tmp_path / "crash.sh").chmod(0o755)
    (tmp_path / "planner.py").write_text(PLANNER)
    (tmp_path / "records").mkdir()
    command = template.replace("{python}", shlex.quote(sys.executable))
    result = apl_here(
        "plan", "--oracle", "--tasks", "1", "--timeout", "5", "--out", tmp_path / "out",
        "--planner", "command", "--planner-command", command,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    (outcome,) = json.loads((tmp_path / "out" / "results.json").read_text())["outcomes"]
    assert all(part in outcome["reason"] for part in REASONS["crash"]), outcome["reason"]


def test_a_learning_run_goes_on_through_every_kind_of_planner_fault(tmp_path: Path) -> None:
    command, records = _command(tmp_path, "cycle")
    # members on every row: two bootstrap members' bags of the initial 1 + 1 atoms can hold
    # one class, and a goal that then "holds initially" calls no planner at all
    config = fast_toml(tmp_path, ENSEMBLE_OPTIONS + "bootstrap = false\n", ensemble=False)
    result = apl_here(
        "learn", "--transitions", "12", "--tasks", "3", "--eval-every", "1", "--json",
        "--config", config, "--out", tmp_path / "run",
        "--planner", "command", "--planner-command", command, "--planner-memory", "256",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["done"] is True
    lines = metrics(tmp_path / "run")
    assert len(lines) == 5 and all(line["planning_failures"] == 3 for line in lines)
    modes = {record.name.split("-")[1] for record in records.iterdir()}
    assert modes == set(REASONS)
    assert _assert_no_planner_left(records) >= 15
    log = (tmp_path / "run" / "log.txt").read_text()  # each failure, with its reason
    assert log.count("planning failure") == 15
    for parts in REASONS.values():
        assert all(part in log for part in parts), parts
