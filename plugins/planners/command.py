"""Any PDDL planner binary, run from a command template, read back from IPC plan files.

Shaped after unified-planning's ``PDDLPlanner``: the planner supplies only its command line;
this class writes the files, runs the process under a timeout and parses the plan. The
template is split with :func:`shlex.split` once and placeholders are replaced *inside* each
argv item, and the process runs without a shell, so paths with spaces, quotes or ``;`` in
them reach the planner as single arguments and are never interpreted.

The process runs in its own session (process group); on a timeout, and after every run,
the whole group is killed with SIGKILL, so no planner subprocess outlives ``solve``. The
timeout is CPU seconds of the planner's process tree, with the wall clock as a safety net
at a multiple of it (:mod:`apl.planning.clock`); the CPU seconds the planner used come back
as the metric ``child_cpu_s``, for the caller's own clock.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import resource
import shlex
import shutil
import signal
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import psutil

from apl.lifeline import die_with_parent
from apl.planning.clock import WALL_FACTOR
from apl.planning.planner import PlanResult, PlanStatus

REQUIRED = ("{domain}", "{problem}", "{plan}")
_ACTION = re.compile(r"\(\s*([^\s();]+(?:\s+[^\s();]+)*)\s*\)")
_COST = re.compile(r";\s*cost\s*=\s*([0-9]+(?:\.[0-9]+)?)")


class PlanFileError(ValueError):
    """A plan file with a line that is neither an action, a comment nor blank."""


def read_plan_file(path: Path) -> tuple[list[str], float | None]:
    """The actions of an IPC plan file and the cost its ``; cost = N`` comment gives, if any."""
    steps: list[str] = []
    cost: float | None = None
    for number, raw in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith(";"):
            found = _COST.match(line)
            if found:
                cost = float(found.group(1))
            continue
        action = _ACTION.fullmatch(line)
        if action is None:
            raise PlanFileError(f"{path.name} line {number} is not an action: {line[:80]!r}")
        steps.append("(" + " ".join(action.group(1).split()) + ")")
    return steps, cost


def _plan_files(plan: Path) -> list[Path]:
    """``plan`` itself, then ``plan.1``, ``plan.2``, ... in numeric order, those that exist."""
    numbered = [p for p in plan.parent.glob(plan.name + ".*") if p.suffix[1:].isdigit()]
    numbered.sort(key=lambda p: int(p.suffix[1:]))
    return ([plan] if plan.is_file() else []) + numbered


def _limits(memory_mb: int | None, timeout: float) -> Callable[[], None]:
    """What the planner process gets between fork and exec: an address-space cap if asked
    for; a kernel CPU limit a second past ``timeout`` per process, the backstop should
    apl's own watch (:func:`_wait`) be gone; and death with apl (apl.lifeline)."""
    parent = os.getpid()
    cpu_s = math.ceil(timeout) + 1 if math.isfinite(timeout) else None

    def apply() -> None:
        if memory_mb is not None:
            limit = memory_mb * 1024 * 1024
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
        if cpu_s is not None:
            resource.setrlimit(resource.RLIMIT_CPU, (cpu_s, cpu_s + 1))
        die_with_parent(parent)

    return apply


def _kill_group(pgid: int) -> None:
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(pgid, signal.SIGKILL)


def _last_line(folder: Path) -> str:
    """The planner's last line on stderr, or on stdout where stderr is empty."""
    for name in ("stderr.txt", "stdout.txt"):
        text = (folder / name).read_text(errors="replace")
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        if lines:
            return lines[-1][:200]
    return "(no output)"


def _exit(code: int) -> str:
    if code >= 0:
        return f"exited with code {code}"
    try:
        return f"was killed by {signal.Signals(-code).name}"
    except ValueError:
        return f"was killed by signal {-code}"


def _from_here(argv: list[str]) -> list[str]:
    """``argv`` with its relative paths made absolute against the current directory, since
    the planner runs in a temporary folder: the program when it names a path (has a
    ``/``; a bare name is looked up on PATH), and each argument spelled ``./...`` or ``../...``.
    """
    here = Path.cwd()
    first = [str(here / argv[0]) if "/" in argv[0] and not os.path.isabs(argv[0]) else argv[0]]
    return first + [str(here / a) if a.startswith(("./", "../")) else a for a in argv[1:]]


def _check_program(program: str, command: str) -> None:
    """Refuse a command whose program is not there, before any task: a path that is not
    an executable file, or a bare name found nowhere on PATH."""
    if "/" in program:
        found = os.path.isfile(program) and os.access(program, os.X_OK)
        where = "no executable file there"
    else:
        found = shutil.which(program) is not None
        where = "not found on PATH"
    if not found:
        raise ValueError(
            f"planner command {command!r}: cannot run {program!r} ({where}); install it or "
            "give its full path"
        )


def _tree(pid: int) -> list[int]:
    """``pid`` and its descendants. Linux lists each thread's children in /proc, a few
    small reads; psutil's own walk reads every process on the machine (4 ms a call here,
    against 0.3 ms), which elsewhere is the fallback."""
    if not os.path.isdir(f"/proc/{pid}/task"):
        with contextlib.suppress(psutil.Error):
            return [pid, *(p.pid for p in psutil.Process(pid).children(recursive=True))]
        return [pid]
    found, i = [pid], 0
    while i < len(found):
        with contextlib.suppress(OSError):
            for thread in os.listdir(f"/proc/{found[i]}/task"):
                with open(f"/proc/{found[i]}/task/{thread}/children") as children:
                    found.extend(int(child) for child in children.read().split())
        i += 1
    return found


def _group_cpu_s(pid: int) -> float:
    """CPU seconds used so far by process ``pid`` and its descendants, the ones they have
    reaped included (a driver's finished translator counts in the driver's children)."""
    total = 0.0
    for member in _tree(pid):
        with contextlib.suppress(psutil.Error):
            times = psutil.Process(member).cpu_times()
            total += times.user + times.system + times.children_user + times.children_system
    return total


def _wait(proc: subprocess.Popen[bytes], timeout: float) -> tuple[int, float, str]:
    """Wait for ``proc`` while its process tree has used at most ``timeout`` CPU seconds
    and the wall clock has not passed its safety net (apl.planning.clock); returns the
    exit code, the CPU seconds of the process and the children it reaped, and which limit
    made apl kill it ("" if none). Polled, with a pause that grows to 50 ms: a planner
    that ends in a millisecond is not kept waiting for the first poll."""
    wall_limit = timeout * WALL_FACTOR
    began = time.perf_counter()
    pause = 0.001
    seen = 0.0  # the tree's CPU seconds at the last poll: a killed grandchild is reaped by init
    limit = ""
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid:
            break
        seen = _group_cpu_s(proc.pid)
        if time.perf_counter() - began > wall_limit:
            limit = f"{wall_limit:g} s of wall clock (the safety net)"
        elif seen > timeout:
            limit = f"{timeout:g} CPU s"
        if limit:
            _kill_group(proc.pid)
            _, status, usage = os.wait4(proc.pid, 0)
            break
        time.sleep(pause)
        pause = min(2 * pause, 0.05)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, max(seen, usage.ru_utime + usage.ru_stime), limit


class CommandPlanner:
    """A planner binary run as ``command``, e.g. ``"fd --plan-file {plan} {domain} {problem}"``.

    ``{domain}``, ``{problem}`` and ``{plan}`` are required; ``{max_plans}`` is optional,
    for planners that take k on the command line. Plans are read from the file ``{plan}``
    and from ``{plan}.1``, ``{plan}.2``, ... if the tool writes those; set ``multi_plan``
    when it does. ``memory_mb`` caps the address space of the planner process. A relative
    path to the planner (``./crash.sh``) is taken from the current directory, where the
    command was given, though the planner runs in a temporary folder.
    """

    name = "command"

    def __init__(
        self, command: str | None = None, memory_mb: int | None = None, multi_plan: bool = False
    ):
        if command is None:  # a default only to say how to give it
            raise ValueError(
                "the command planner needs its command, 'TOOL {domain} {problem} {plan}': "
                "give --planner-command, or command in a config's planner_options table"
            )
        try:
            argv = shlex.split(command)
        except ValueError as err:
            raise ValueError(f"cannot split planner command {command!r}: {err}") from None
        missing = [p for p in REQUIRED if not any(p in arg for arg in argv)]
        if missing:
            raise ValueError(f"planner command {command!r} lacks {', '.join(missing)}")
        if memory_mb is not None and memory_mb < 1:
            raise ValueError(f"memory_mb must be a positive number of MiB, got {memory_mb}")
        self.command = command
        self.memory_mb = memory_mb
        self.multi_plan = multi_plan
        self._argv = _from_here(argv)
        _check_program(self._argv[0], command)

    def _argv_for(self, values: dict[str, str]) -> list[str]:
        argv = []
        for arg in self._argv:
            for key, value in values.items():
                arg = arg.replace(key, value)
            argv.append(arg)
        return argv

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        """Write the task, run the command under ``timeout`` CPU seconds, read the plan files."""
        if max_plans < 1:
            raise ValueError(f"max_plans must be at least 1, got {max_plans}")
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(prefix="apl-plan-") as tmp:
            folder = Path(tmp)
            (folder / "domain.pddl").write_text(domain)
            (folder / "problem.pddl").write_text(problem)
            plan = folder / "plan"
            argv = self._argv_for(
                {
                    "{domain}": str(folder / "domain.pddl"),
                    "{problem}": str(folder / "problem.pddl"),
                    "{plan}": str(plan),
                    "{max_plans}": str(max_plans),
                }
            )
            result = self._run(argv, folder, plan, max_plans, timeout)
        result.metrics["plan_time_s"] = time.perf_counter() - start
        return result

    def _run(
        self, argv: list[str], folder: Path, plan: Path, max_plans: int, timeout: float
    ) -> PlanResult:
        with open(folder / "stdout.txt", "wb") as out, open(folder / "stderr.txt", "wb") as err:
            try:
                proc = subprocess.Popen(
                    argv,
                    cwd=folder,
                    stdin=subprocess.DEVNULL,
                    stdout=out,
                    stderr=err,
                    start_new_session=True,
                    preexec_fn=_limits(self.memory_mb, timeout),
                )
            except OSError as error:
                return PlanResult(PlanStatus.ERROR, message=f"cannot run {argv[0]!r}: {error}")
            try:
                code, cpu_s, limit = _wait(proc, timeout)
            finally:
                _kill_group(proc.pid)  # stragglers the planner left in its group
        metrics: dict[str, float] = {"child_cpu_s": cpu_s}
        if limit:
            return PlanResult(
                PlanStatus.TIMEOUT, metrics=metrics, message=f"{argv[0]} killed after {limit}"
            )
        metrics["exit_code"] = code
        try:
            read = [read_plan_file(path) for path in _plan_files(plan)]
        except PlanFileError as error:
            return PlanResult(PlanStatus.ERROR, metrics=metrics, message=str(error))
        plans: list[list[str]] = []
        # best first: by the cost comment where given, else by length; stable on file order
        for steps, _ in sorted(read, key=lambda sc: len(sc[0]) if sc[1] is None else sc[1]):
            if steps not in plans:
                plans.append(steps)
        if plans:
            return PlanResult(PlanStatus.SOLVED, plans=plans[:max_plans], metrics=metrics)
        if code != 0:
            message = f"{argv[0]} {_exit(code)} and wrote no plan: {_last_line(folder)}"
            return PlanResult(PlanStatus.ERROR, metrics=metrics, message=message)
        return PlanResult(
            PlanStatus.UNSOLVABLE, metrics=metrics, message=f"{argv[0]} exited 0 without a plan"
        )
