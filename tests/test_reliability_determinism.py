"""A run's results do not depend on what else the machine is doing (issue 16 item 9).

Two runs of one seed started together on busy cores used to solve different tasks, for
two reasons: wall-clock limits decided outcomes (now counted in work: the planner's
search budget, refinement samples; the clock is a safety net counted in ``timeouts``),
and each process hashed strings with its own random seed, which orders pyperplan's
ground actions and so its choice among equally short plans (now every command runs
under ``PYTHONHASHSEED=0``, ``apl.cli.entry``). So two runs of one config, started at once
under different hash seeds while a third process keeps a core busy, must write the same
metrics but for the seconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.reliability_support import APL

#: metrics fields that measure time, the only ones allowed to differ
CLOCK_FIELDS = {"elapsed_s", "eval_s"}


def _metrics(run_dir: Path) -> list[dict[str, Any]]:
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [{k: v for k, v in json.loads(line).items() if k not in CLOCK_FIELDS} for line in lines]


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
                env={**os.environ, "PYTHONHASHSEED": hash_seed},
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
    # last: the last depends on the processor's rounding (4 of 20 at 15 transitions on
    # session 13's Intel Xeon, 2 on session 14's AMD EPYC, whose evaluations read 2, 6, 6,
    # 4 and 2 of 20 at 3-15 transitions)
    assert len(first) == 6 and max(m["solved"] for m in first) >= 3, first
    assert first == second
