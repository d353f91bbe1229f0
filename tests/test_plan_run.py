"""``apl plan --run RUN`` evaluates as many tasks as the run did, from the run's own task
stream, unless ``--tasks`` or ``--seed`` say otherwise, and the README's synopsis of it
lists ``--tasks``."""

from __future__ import annotations

import json
from pathlib import Path

from reliability_support import apl_here, fast_toml

ROOT = Path(__file__).parents[1]
#: a small planning budget: the learned models of a run of no transitions solve little
QUICK = ("--timeout", "0.5", "--max-samples", "50", "--json")


def test_plan_run_evaluates_the_runs_own_task_count(tmp_path: Path) -> None:
    run = tmp_path / "run"
    learned = apl_here(
        "learn", "--approach", "no-explore", "--config", fast_toml(tmp_path),
        "--transitions", "0", "--tasks", "2", "--out", run, "--json",
    )  # fmt: skip
    assert learned.returncode == 0, learned.stderr
    for given, tasks in (((), 2), (("--tasks", "1"), 1)):
        planned = apl_here("plan", "--run", run, *given, *QUICK)
        assert planned.returncode == 0, planned.stderr
        assert json.loads(planned.stdout)["tasks"] == tasks


def test_the_readme_synopsis_of_plan_run_lists_tasks() -> None:
    rows = [
        line
        for line in (ROOT / "README.md").read_text().splitlines()
        if line.startswith("| `apl plan --run RUN")
    ]
    assert len(rows) == 1 and "[--tasks N]" in rows[0], rows


def test_plan_run_plans_the_runs_own_task_stream(tmp_path: Path) -> None:
    """A seed-3 run's ``plan --run`` plans the tasks the run was evaluated on, its seed's
    stream, not seed 0's, unless ``--seed`` says otherwise; the report says which."""
    run = tmp_path / "run"
    learned = apl_here(
        "learn", "--approach", "no-explore", "--config", fast_toml(tmp_path), "--seed", "3",
        "--transitions", "0", "--tasks", "1", "--out", run, "--json",
    )  # fmt: skip
    assert learned.returncode == 0, learned.stderr
    for given, seed in (((), 3), (("--seed", "0"), 0)):
        planned = apl_here("plan", "--run", run, *given, *QUICK)
        assert planned.returncode == 0, planned.stderr
        assert json.loads(planned.stdout)["seed"] == seed
    oracle = apl_here("plan", "--oracle", "--tasks", "1", *QUICK)
    assert oracle.returncode == 0, oracle.stderr
    assert json.loads(oracle.stdout)["seed"] == 0
