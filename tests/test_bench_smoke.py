"""The benchmarks still run end to end (tiny budgets; no timing assertions)."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

import apl
from apl import checkpoint
from apl.registry import Registry

BENCH = Path(__file__).resolve().parents[1] / "bench" / "full_run.py"
CLASSIFIERS = BENCH.with_name("classifiers.py")
EVALUATION = BENCH.with_name("evaluation.py")
REFIT = BENCH.with_name("refit.py")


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


@pytest.mark.slow  # three fresh processes, each importing torch
def test_classifier_benchmark_trains_every_mode() -> None:
    """It once failed on every size: its fixed step count asked for ``tol = 0``, which the
    ensemble's option check came to refuse."""
    argv = [str(CLASSIFIERS), "--sizes", "30", "--iterations", "5", "--repeats", "1"]
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    rows = [line.split() for line in result.stdout.splitlines()]
    assert {row[1] for row in rows if row and row[0] == "30"} == {"loop", "batch10", "default"}


def test_evaluation_benchmark_gives_one_digest_for_one_build(tmp_path: Path) -> None:
    """Two builds are compared by its digest, so repeating an evaluation in one build must
    give the same outcomes, plans and actions (the sample budget decides, not the clock)."""
    run = tmp_path / "run"
    config = {"domain": "pickplace1d", "eval_every": 100, "eval_tasks": 1}
    apl.learn(config, out=run, transitions=12)
    argv = [str(EVALUATION), str(run), "--tasks", "5", "--repeats", "2"]
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    assert isinstance(figures["digest"], str) and len(figures["digest"]) == 64
    assert len(figures["cpu_s"]) == 2 and figures["tasks"] == 5


def test_refit_benchmark_refits_the_runs_labels_with_the_options_given(tmp_path: Path) -> None:
    """It refits each predicate on the checkpoint's labels, and an option given on its
    command line reaches the classifier: a member count of 3 keeps at most 3 members."""
    run = tmp_path / "run"
    apl.learn({"domain": "pickplace1d", "eval_every": 100, "eval_tasks": 1}, out=run, transitions=6)
    domain = Registry.discover().create("domains", "pickplace1d")
    dataset = checkpoint.load(run / "checkpoint.json", domain).dataset
    labels = Counter(example.atom.predicate.name for example in dataset)
    argv = [str(REFIT), str(run), "--option", "n_members=3", "--option", "fail_gap=-Infinity"]
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    assert figures["options"] == {"n_members": 3, "fail_gap": -math.inf}
    assert {name: f["labels"] for name, f in figures["predicates"].items()} == labels
    assert all(1 <= len(f["losses"]) <= 3 for f in figures["predicates"].values())
    bad = subprocess.run([sys.executable, str(REFIT), str(run), "--option", "n_members"],
                         capture_output=True, text=True, timeout=300)  # fmt: skip
    assert bad.returncode != 0 and "KEY=VALUE" in bad.stderr
    first = len(dataset) // 2  # an earlier retraining: the atoms that had arrived by then
    argv = [str(REFIT), str(run), "--labels", str(first)]
    result = subprocess.run([sys.executable, *argv], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout.strip().splitlines()[-1])
    earlier = Counter(example.atom.predicate.name for example in dataset.examples[:first])
    assert figures["labels"] == first
    assert {name: f["labels"] for name, f in figures["predicates"].items()} == earlier
