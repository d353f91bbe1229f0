"""The whole-run benchmark still runs end to end (tiny budget; no timing assertions)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[1] / "bench" / "full_run.py"


def test_full_run_smoke_reports_the_time_split() -> None:
    result = subprocess.run(
        [sys.executable, str(BENCH), "--smoke"], capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    assert figures["transitions"] > 0
    assert set(figures["seconds"]) == {"training", "exploration", "evaluation", "other"}
    assert figures["calls"]["training"] == figures["episodes"] + 1
    assert figures["calls"]["evaluation"] >= 2
    assert figures["peak_rss_mib"] > 0
    assert figures["eval_compute_s"] >= 0 and figures["cpu_s"] > 0
