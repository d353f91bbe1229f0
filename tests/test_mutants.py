"""The mutation check as a test (slow tier, about a minute): every fault planted by
tests/mutants.py makes at least one of its default-tier tests fail, and those tests pass
without it. See tests/README.md."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_every_planted_fault_is_caught_by_the_default_tier() -> None:
    sys.path.insert(0, str(ROOT / "tests"))
    try:
        from mutants import MUTANTS
    finally:
        sys.path.remove(str(ROOT / "tests"))
    required = {"entropy-asks-all", "lookahead-worst", "ensemble-one-member",
                "sampler-fits-skipped", "sketch-not-forbidden"}  # fmt: skip
    assert required <= set(MUTANTS)
    done = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "mutants.py"), "--baseline"],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )  # fmt: skip
    print(done.stdout)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.count(": caught (") == len(MUTANTS)
