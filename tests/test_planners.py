"""Every registered planner passes check_planner; the command planner survives bad binaries.

The misbehaving planners are real processes (tiny Python scripts), not mocks: one crashes,
one hangs with a child of its own, one writes garbage, one runs out of memory. The command
planner is also run against the real Fast Downward driver that up-fast-downward ships.
"""

from __future__ import annotations

import shlex
import sys
import threading
import time
from pathlib import Path

import psutil
import pytest
import up_fast_downward

from apl.planning.clock import WALL_FACTOR
from apl.planning.planner import PlanResult, PlanStatus, TaskPlanner
from apl.registry import PluginError, Registry
from apl.testing import check_planner
from apl.testing.planners import DOMAIN, SOLVABLE, pigeonhole, validate_plan

REGISTRY = Registry.discover(use_env=False)
FD_DRIVER = Path(up_fast_downward.__file__).parent / "downward" / "fast-downward.py"
PYTHON = shlex.quote(sys.executable)
FILES = "{domain} {problem} {plan}"
#: how long past its timeout a planner may take to return and a killed process to be gone,
#: on a loaded machine: process start-up, unified-planning's ~1 s polling of anytime
#: engines, and two busy cores (the planners return within about 1.5 s on an idle one)
LOADED_SLACK = 15.0


def fast_downward_command() -> str:
    driver = shlex.quote(str(FD_DRIVER))
    search = shlex.quote("astar(lmcut())")
    return f"{PYTHON} {driver} --plan-file {{plan}} {{domain}} {{problem}} --search {search}"


def CommandPlanner(command: str, **options: object) -> TaskPlanner:
    """The ``command`` plugin, made through the registry as the CLI makes it."""
    planner: TaskPlanner = REGISTRY.create("planners", "command", command=command, **options)
    return planner


def script(folder: Path, body: str, name: str = "planner.py") -> str:
    """Write a Python planner script and return the start of its command template."""
    path = folder / name
    path.write_text("import os, subprocess, sys, time\n" + body)
    return f"{PYTHON} {shlex.quote(str(path))}"


def alive(pid: int) -> bool:
    """True while ``pid`` runs; a zombie (dead, not yet reaped) does not count."""
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def wait_dead(pids: set[int], grace: float = LOADED_SLACK) -> set[int]:
    """The pids still alive after ``grace`` seconds (SIGTERM takes a moment)."""
    deadline = time.monotonic() + grace
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return {p for p in pids if alive(p)}


def solve_watching_children(
    planner: TaskPlanner, domain: str, problem: str, timeout: float
) -> tuple[PlanStatus, set[int]]:
    """Solve while recording every descendant process that appears; return status and pids.

    Processes alive before the solve (a multiprocessing resource tracker an earlier test
    started, which lives as long as this process) are not the planner's and are left out."""
    me = psutil.Process()
    before = {c.pid for c in me.children(recursive=True)}
    seen: set[int] = set()
    done = threading.Event()

    def watch() -> None:
        while not done.is_set():
            seen.update(c.pid for c in me.children(recursive=True))
            time.sleep(0.02)

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        result = planner.solve(domain, problem, max_plans=1, timeout=timeout)
    finally:
        done.set()
        watcher.join()
    return result.status, seen - before


# --- every registered planner passes the conformance check ---------------------------------


@pytest.mark.parametrize("name", [n for n in REGISTRY.names("planners") if n != "command"])
def test_registered_planner_conforms(name: str) -> None:
    check_planner(REGISTRY.create("planners", name))


class _SlowToReturn:
    """pyperplan, but on the check's pigeonhole task it computes ``cpu_s`` CPU seconds and
    then waits ``wait_s`` without computing (a process waiting for a busy core) before it
    reports the timeout."""

    name = "slow-to-return"
    multi_plan = True

    def __init__(self, cpu_s: float, wait_s: float) -> None:
        self.inner = REGISTRY.create("planners", "pyperplan")
        self.cpu_s, self.wait_s = cpu_s, wait_s

    def solve(self, domain: str, problem: str, *, max_plans: int, timeout: float) -> PlanResult:
        if "pigeonhole" not in problem:
            return self.inner.solve(domain, problem, max_plans=max_plans, timeout=timeout)
        start = time.thread_time()
        while time.thread_time() - start < self.cpu_s:
            pass
        time.sleep(self.wait_s)
        return PlanResult(PlanStatus.TIMEOUT, message="out of time")


def test_check_planner_counts_the_cpu_seconds_a_timeout_counts() -> None:
    """Time spent waiting for a core is not the planner's: 0.2 CPU s and 5.2 s of waiting
    (more than the 5 s a wall-clock check allowed) passes; 5.5 CPU s fails, as does
    waiting past the planner's own wall-clock safety net."""
    check_planner(_SlowToReturn(cpu_s=0.2, wait_s=5.2))
    with pytest.raises(AssertionError, match=r"check_planner\[timeout\]: .* used 5\.\d CPU s"):
        check_planner(_SlowToReturn(cpu_s=5.5, wait_s=0.0))
    with pytest.raises(AssertionError, match=r"of wall clock with a 1 s timeout"):
        check_planner(_SlowToReturn(cpu_s=0.0, wait_s=WALL_FACTOR + 5))


def test_up_prefix_planner_conforms() -> None:
    planner = REGISTRY.create("planners", "up:fast-downward")
    assert planner.name == "up:fast-downward"
    check_planner(planner)


def test_command_planner_conforms_with_real_fast_downward() -> None:
    check_planner(CommandPlanner(fast_downward_command()))


def test_unknown_up_engine_names_the_installed_ones() -> None:
    with pytest.raises(PluginError, match=r"no oneshot planner 'nope'.*fast-downward"):
        REGISTRY.create("planners", "up:nope")


# --- what the contract does not spell out but the bilevel planner relies on -----------------


def test_pyperplan_gives_every_optimal_ordering_first() -> None:
    problem = THREE_BLOCKS
    result = REGISTRY.create("planners", "pyperplan").solve(
        DOMAIN, problem, max_plans=8, timeout=10
    )
    assert result.status is PlanStatus.SOLVED
    assert [len(p) for p in result.plans[:6]] == [6] * 6  # 3! orders of the three blocks
    assert len({tuple(p) for p in result.plans}) == len(result.plans)
    assert all(validate_plan(DOMAIN, problem, p) for p in result.plans)


_BLOCKS = ["b0", "b1", "b2"]
#: three blocks to three targets: 3! optimal orders, a task with some search in it
THREE_BLOCKS = f"""(define (problem three) (:domain apl-check)
  (:objects robby - robot {" ".join(_BLOCKS)} - block t0 t1 t2 - target)
  (:init (hand-empty robby) {" ".join(f"(loose {b})" for b in _BLOCKS)})
  (:goal (and (covers b0 t0) (covers b1 t1) (covers b2 t2))))"""


def test_portfolio_hands_a_task_beyond_pyperplans_budget_to_symk() -> None:
    """A work budget stops pyperplan deterministically (BUDGET, nothing proven); the
    portfolio then asks SymK, which returns valid plans as short as pyperplan's."""
    problem = THREE_BLOCKS
    unbounded = REGISTRY.create("planners", "pyperplan").solve(
        DOMAIN, problem, max_plans=4, timeout=10
    )
    work = int(unbounded.metrics["work"])
    budgeted = REGISTRY.create("planners", "pyperplan", max_work=work // 4).solve(
        DOMAIN, problem, max_plans=4, timeout=10
    )
    assert budgeted.status is PlanStatus.BUDGET and budgeted.metrics["work"] <= work // 2
    portfolio = REGISTRY.create("planners", "portfolio", max_work=work // 4)
    result = portfolio.solve(DOMAIN, problem, max_plans=4, timeout=30)
    assert result.status is PlanStatus.SOLVED and result.metrics["fallbacks"] == 1
    assert [len(p) for p in result.plans] == [len(p) for p in unbounded.plans]
    assert all(validate_plan(DOMAIN, problem, p) for p in result.plans)
    small = REGISTRY.create("planners", "portfolio").solve(
        DOMAIN, SOLVABLE, max_plans=2, timeout=10
    )
    assert small.status is PlanStatus.SOLVED and "fallbacks" not in small.metrics


def test_pyperplan_goal_already_true_is_the_empty_plan() -> None:
    problem = SOLVABLE.replace("(loose b0) (loose b1))", "(covers b0 t0) (covers b1 t1))")
    result = REGISTRY.create("planners", "pyperplan").solve(
        DOMAIN, problem, max_plans=3, timeout=10
    )
    assert result.status is PlanStatus.SOLVED and result.plans == [[]]


@pytest.mark.filterwarnings("ignore:Name robot already defined")
@pytest.mark.parametrize("name", ["pyperplan", "fast-downward", "symk"])
def test_object_may_share_its_types_name(name: str) -> None:
    problem = SOLVABLE.replace("robby", "robot")
    result = REGISTRY.create("planners", name).solve(DOMAIN, problem, max_plans=1, timeout=30)
    assert result.status is PlanStatus.SOLVED
    assert result.plans[0][0].startswith("(pick robot ")
    assert validate_plan(DOMAIN, problem, result.plans[0])


@pytest.mark.parametrize("name", ["fast-downward", "symk"])
def test_up_engine_timeout_leaves_no_process_and_no_file(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)  # Fast Downward's driver writes output.sas here unless told
    start = time.perf_counter()
    status, pids = solve_watching_children(
        REGISTRY.create("planners", name), *pigeonhole(10), timeout=1.0
    )
    assert status is PlanStatus.TIMEOUT  # pigeonhole(10) takes far longer than 1 s to refute
    assert time.perf_counter() - start < 1.0 + LOADED_SLACK
    assert pids, "the engine should have run in a subprocess"
    assert not wait_dead(pids)
    assert not list(tmp_path.iterdir())


def test_up_engines_run_concurrently_without_sharing_files() -> None:
    other = SOLVABLE.replace("(covers b1 t1)", "(covers b1 t0)")
    planner = REGISTRY.create("planners", "fast-downward")
    results: list[tuple[str, list[list[str]]]] = []

    def solve(problem: str) -> None:
        results.append((problem, planner.solve(DOMAIN, problem, max_plans=1, timeout=30).plans))

    threads = [threading.Thread(target=solve, args=(p,)) for p in (SOLVABLE, other) * 2]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(results) == 4 and all(len(plans) == 1 for _, plans in results)
    assert all(validate_plan(DOMAIN, problem, plans[0]) for problem, plans in results)


# --- the command planner against misbehaving binaries ---------------------------------------


def test_command_reads_numbered_plan_files_best_first(tmp_path: Path) -> None:
    body = """
plan = sys.argv[1].removeprefix("--out=")
steps = ["(pick robby b0)", "(place robby b0 t0)", "(pick robby b1)", "(place robby b1 t1)"]
longer = steps[:2] + ["(pick robby b0)", "(place robby b0 t0)"] + steps[2:]
open(plan + ".1", "w").write("\\n".join(longer) + "\\n; cost = 6 (unit cost)\\n")
open(plan + ".2", "w").write("; a comment\\n" + "\\n".join(steps) + "\\n; cost = 4 (unit cost)\\n")
"""
    cmd = script(tmp_path, body) + " --out={plan} {domain} {problem}"
    planner = CommandPlanner(cmd, multi_plan=True)
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=5, timeout=10)
    assert result.status is PlanStatus.SOLVED
    assert [len(p) for p in result.plans] == [4, 6]
    assert planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10).plans == result.plans[:1]


def test_command_crash_is_an_error_with_code_and_stderr(tmp_path: Path) -> None:
    cmd = script(tmp_path, "print('bad things', file=sys.stderr)\nsys.exit(3)\n")
    result = CommandPlanner(f"{cmd} {FILES}").solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10)
    assert result.status is PlanStatus.ERROR and not result.plans
    assert "code 3" in result.message and "bad things" in result.message


def test_command_hang_is_killed_with_its_children(tmp_path: Path) -> None:
    pid_file = tmp_path / "pids"
    body = f"""
child = subprocess.Popen(["sleep", "1000"])
open({str(pid_file)!r}, "w").write(f"{{os.getpid()}} {{child.pid}}")
time.sleep(1000)
"""
    planner = CommandPlanner(f"{script(tmp_path, body)} {FILES}")
    start = time.perf_counter()
    # a sleeper uses no CPU: the wall clock's safety net stops it, at WALL_FACTOR x 0.2 s
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=0.2)
    assert result.status is PlanStatus.TIMEOUT and not result.plans
    assert "wall clock (the safety net)" in result.message
    assert time.perf_counter() - start < 0.2 * WALL_FACTOR + LOADED_SLACK  # it sleeps 1,000 s
    pids = {int(p) for p in pid_file.read_text().split()}
    assert len(pids) == 2 and not wait_dead(pids)


def test_command_timeout_counts_the_cpu_seconds_of_the_planners_processes(
    tmp_path: Path,
) -> None:
    """A planner's timeout is CPU seconds of its process tree (apl.planning.clock): one
    whose child computes is stopped at the limit, though the wall clock has room; one that
    waits longer than its timeout and then answers is heard. ``child_cpu_s`` says what it
    used, for the caller's clock."""
    busy = 'subprocess.Popen([sys.executable, "-c", "while True: pass"]).wait()\n'
    planner = CommandPlanner(f"{script(tmp_path, busy)} {FILES}")
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=0.5)
    assert result.status is PlanStatus.TIMEOUT and "0.5 CPU s" in result.message
    assert result.metrics["child_cpu_s"] >= 0.4
    slow = "time.sleep(0.8)\nopen(sys.argv[3], 'w').write('(pick robby b0)')\n"
    planner = CommandPlanner(f"{script(tmp_path, slow)} {FILES}")
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=0.5)
    assert result.status is PlanStatus.SOLVED, result.message
    assert result.metrics["plan_time_s"] > 0.5 > result.metrics["child_cpu_s"]


def test_command_garbage_plan_names_the_bad_line(tmp_path: Path) -> None:
    body = "open(sys.argv[3], 'w').write('(pick robby b0)\\nI am not an action\\n')\n"
    planner = CommandPlanner(f"{script(tmp_path, body)} {FILES}")
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10)
    assert result.status is PlanStatus.ERROR and not result.plans
    assert "line 2" in result.message and "I am not an action" in result.message


def test_command_memory_cap_stops_a_greedy_planner(tmp_path: Path) -> None:
    body = "hog = bytearray(4 * 1024 ** 3)\nopen(sys.argv[3], 'w').write('(pick robby b0)')\n"
    planner = CommandPlanner(f"{script(tmp_path, body)} {FILES}", memory_mb=256)
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10)
    assert result.status is PlanStatus.ERROR and "MemoryError" in result.message


def test_command_path_with_shell_syntax_is_one_argument(tmp_path: Path) -> None:
    folder = tmp_path / """x; rm -rf victim; echo 'single' "double" $HOME"""
    folder.mkdir()
    victim = tmp_path / "victim"
    victim.mkdir()
    body = """
assert "; rm -rf victim;" in sys.argv[0] and len(sys.argv) == 4, sys.argv
steps = ["(pick robby b0)", "(place robby b0 t0)", "(pick robby b1)", "(place robby b1 t1)"]
open(sys.argv[3], "w").write("\\n".join(steps))
"""
    planner = CommandPlanner(f"{script(folder, body)} {FILES}")
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10)
    assert result.status is PlanStatus.SOLVED, result.message
    assert victim.is_dir()


@pytest.mark.parametrize(
    ("command", "message"),
    [
        ("planner {domain} {problem}", r"lacks \{plan\}"),
        ("planner", r"lacks \{domain\}, \{problem\}, \{plan\}"),
        ("planner 'unclosed {domain} {problem} {plan}", "cannot split"),
    ],
)
def test_command_template_is_checked_up_front(command: str, message: str) -> None:
    with pytest.raises(ValueError, match=message) as info:
        CommandPlanner(command)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("program", "where"),
    [("/nonexistent/planner", "no executable file there"), ("nosuchtool", "not found on PATH")],
)
def test_command_missing_binary_is_refused_before_any_task(program: str, where: str) -> None:
    with pytest.raises(ValueError, match=f"cannot run '{program}' \\({where}\\)"):
        CommandPlanner(f"{program} {{domain}} {{problem}} {{plan}}")


def test_command_binary_gone_after_the_check_is_an_error(tmp_path: Path) -> None:
    program = tmp_path / "planner"
    program.write_text("#!/bin/sh\n")
    program.chmod(0o755)
    planner = CommandPlanner(f"{program} {{domain}} {{problem}} {{plan}}")
    program.unlink()
    result = planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=10)
    assert result.status is PlanStatus.ERROR and "cannot run" in result.message
