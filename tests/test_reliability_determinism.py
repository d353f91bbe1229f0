"""A run's results do not depend on what else the machine is doing, nor on the process's
hash seed.

Two runs of one seed started together on busy cores used to solve different tasks, for
two reasons: wall-clock limits decided outcomes (now counted in work: the planner's
search budget, refinement samples; the clock is a safety net counted in ``timeouts``),
and each process hashed strings with its own seed, which ordered pyperplan's ground
actions and so its choice among equally short plans. Dask's nanny gives its workers
``PYTHONHASHSEED=6640``, so a sweep cell was another run than the same ``apl learn``. The
pyperplan planner now breaks ties in an order of names
(:mod:`apl.plugins.planners.pyperplan_planner`), so the same config gives the same
metrics, checkpoint and learned PDDL under any hash seed: in a command, in the Python
API, in a sweep's worker and in a test's own process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import pytest

from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.testing.planners import DOMAIN
from tests.reliability_support import APL

#: metrics fields that measure time, the only ones allowed to differ
CLOCK_FIELDS = {"elapsed_s", "eval_s"}

#: three of four blocks to their targets in check_planner's pick-and-place domain: six
#: equally short plans, which the planner orders by its tie-breaks
PROBLEM = """(define (problem three-covers) (:domain apl-check)
  (:objects robby - robot b0 b1 b2 b3 - block t0 t1 t2 t3 - target)
  (:init (hand-empty robby) (loose b0) (loose b1) (loose b2) (loose b3))
  (:goal (and (covers b0 t0) (covers b1 t1) (covers b2 t2))))
"""
_PLAN = """
import json, sys
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
result = PyperplanPlanner().solve(sys.argv[1], sys.argv[2], max_plans=8, timeout=60)
print(json.dumps(result.plans))
"""

#: a PickPlace1D run whose first evaluation (the demonstrations' models, 20 tasks) solved
#: 2 tasks under hash seed 0 and 1 under 6640 before the planner broke ties by name
SHORT_RUN = """\
domain = "pickplace1d"
approach = "main"
seed = 3
transitions = 3
eval_tasks = 20
eval_every = 1
"""
_API_LEARN = """
import sys
import apl
apl.learn(sys.argv[1], out=sys.argv[2])
"""


def _metrics(run_dir: Path) -> list[dict[str, Any]]:
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(line).items() if k not in CLOCK_FIELDS} for line in lines]


def _checkpoint(run_dir: Path) -> dict[str, Any]:
    """checkpoint.json but for its seconds and the digest that covers them."""
    data: dict[str, Any] = json.loads((run_dir / "checkpoint.json").read_text())
    del data["sha256"]
    del data["progress"]["elapsed_s"]
    return data


def _assert_same_run(first: Path, second: Path) -> None:
    """Equal metrics (but for the seconds), checkpoint and learned PDDL."""
    assert _metrics(first) == _metrics(second)
    assert _checkpoint(first) == _checkpoint(second)
    learned = Path("learned", "domain.pddl")
    assert (first / learned).read_text() == (second / learned).read_text()


def _with_hash_seed(hash_seed: str | None) -> dict[str, str]:
    """This process's environment with ``PYTHONHASHSEED`` set to ``hash_seed`` (None: unset,
    a random seed)."""
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONHASHSEED", "APL_PLUGIN_PATH")}
    return env if hash_seed is None else {**env, "PYTHONHASHSEED": hash_seed}


def test_pyperplan_s_plans_do_not_depend_on_the_hash_seed() -> None:
    def plans_under(hash_seed: str) -> list[list[str]]:
        script = [sys.executable, "-c", _PLAN, DOMAIN, PROBLEM]
        done = subprocess.run(
            script, capture_output=True, text=True, env=_with_hash_seed(hash_seed), timeout=120
        )
        assert done.returncode == 0, done.stderr
        plans: list[list[str]] = json.loads(done.stdout)
        return plans

    with ThreadPoolExecutor(2) as pool:
        first, second, third = pool.map(plans_under, ["1", "2", "3"])
    here = PyperplanPlanner().solve(DOMAIN, PROBLEM, max_plans=8, timeout=60).plans
    # the six orders of the three blocks, all of the optimal length: their order is decided
    # by tie-breaks alone
    assert len({tuple(p) for p in first}) == len(first) == 6
    assert {len(p) for p in first} == {6}
    assert first == second == third == here


def test_a_learning_run_does_not_depend_on_the_hash_seed(tmp_path: Path) -> None:
    """``apl learn`` under hash seed 0 and ``apl.learn`` under Dask's 6640, in two
    processes at once: the same run (about 25 s on two cores)."""
    config = tmp_path / "short.toml"
    config.write_text(SHORT_RUN)
    command, api = tmp_path / "command", tmp_path / "api"
    runs = [
        subprocess.Popen(
            args,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            env=_with_hash_seed(hash_seed),
            text=True,
        )
        for args, hash_seed in (
            ([*APL, "learn", "--config", str(config), "--out", str(command)], "0"),
            ([sys.executable, "-c", _API_LEARN, str(config), str(api)], "6640"),
        )
    ]
    errors = [run.communicate(timeout=600)[1] for run in runs]
    assert [run.returncode for run in runs] == [0, 0], errors
    assert len(_metrics(command)) == 2
    _assert_same_run(command, api)


@pytest.mark.slow  # about 40 s on two cores: a local Dask cluster's start and the two runs
def test_a_sweep_cell_is_the_same_run_as_apl_learn(tmp_path: Path) -> None:
    """The sweep's local cluster starts its workers through nannies, which set
    ``PYTHONHASHSEED=6640``; ``apl learn`` runs under a random hash seed."""
    config = tmp_path / "short.toml"
    config.write_text(SHORT_RUN)
    sweep_out, alone = tmp_path / "sweep", tmp_path / "alone"
    sweep = [*APL, "sweep", "--domains", "pickplace1d", "--approaches", "main", "--seeds", "3"]
    sweep += ["--config", str(config), "--workers", "1", "--out", str(sweep_out)]
    learn = [*APL, "learn", "--config", str(config), "--out", str(alone)]
    runs = [
        subprocess.Popen(
            args, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=_with_hash_seed(None)
        )
        for args in (sweep, learn)
    ]
    errors = [run.communicate(timeout=600)[1] for run in runs]
    assert [run.returncode for run in runs] == [0, 0], errors
    _assert_same_run(sweep_out / "pickplace1d" / "main" / "seed3", alone)


@pytest.mark.slow  # about 3 minutes on a busy 2-core machine
def test_two_runs_at_once_on_busy_cores_write_the_same_metrics(tmp_path: Path) -> None:
    args = ["learn", "--approach", "main", "--seed", "3", "--transitions", "15"]
    args += ["--tasks", "20", "--eval-every", "1", "--json"]
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        runs = [
            subprocess.Popen(
                [*APL, *args, "--out", str(tmp_path / name)],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                env=_with_hash_seed(hash_seed),
                text=True,
            )
            for name, hash_seed in (("a", "1"), ("b", "2"))
        ]
        errors = [run.communicate(timeout=1200)[1] for run in runs]
    finally:
        burner.kill()
        burner.wait()
    assert [run.returncode for run in runs] == [0, 0], errors
    first, second = _metrics(tmp_path / "a"), _metrics(tmp_path / "b")
    # a run that learns, so that equal metrics mean something. Its best evaluation, not its
    # last: the last depends on the processor's rounding (4 of 20 at 15 transitions on an
    # AVX-512 Intel Xeon, 2 on an AVX2 AMD EPYC, whose evaluations read 2, 6, 6, 4 and 2 of
    # 20 at 3-15 transitions)
    assert len(first) == 6 and max(m["solved"] for m in first) >= 3, first
    assert first == second
