"""The results folder: finished runs added cell by cell, the sweep skipping what is there,
unfinished runs refused, and ``apl report`` built from the folder.

The runs are real, in the fast config of tests/reliability_support.py (12 transitions, 3
evaluation tasks, small models: a few seconds each); the sweep test starts a one-worker
local cluster, as ``apl sweep`` does, and then shows that a second sweep starts none.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from reliability_support import (
    apl_here,
    fast_config,
    fast_toml,
    learn_in_process,
    one_line_error,
)

from apl import provenance
from apl.config import LearnConfig
from apl.loop import Run, build
from apl.registry import Registry
from apl.report.runs import condition
from apl.results import ResultsError, add, cell_name, check_same, missing

TASKS = 3


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """Two finished fast runs of ``main`` on PickPlace1D, seeds 0 and 1."""
    root = tmp_path_factory.mktemp("runs")
    made = []
    for seed in (0, 1):
        learn_in_process(root / f"seed{seed}", seed=seed)
        made.append(root / f"seed{seed}")
    return made


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file()}


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_add_keeps_only_a_finished_run_s_small_files(runs: list[Path], tmp_path: Path) -> None:
    results = tmp_path / "results"
    done = apl_here("results", "add", runs[0], "--results", results)
    assert done.returncode == 0, done.stderr
    cell = results / "pickplace1d" / "main" / "seed0"
    snapshots = {f"snapshots/{p.name}" for p in (runs[0] / "snapshots").glob("*.npz")}
    assert snapshots  # the Covers figure's: episodes 0, 1, 2
    kept = {"config.json", "metrics.jsonl", "learned/domain.pddl", "summary.json"}
    assert files_under(cell) == kept | snapshots  # no checkpoint, log or learned problems
    for name in ("config.json", "metrics.jsonl", "learned/domain.pddl"):
        assert (cell / name).read_bytes() == (runs[0] / name).read_bytes()
    summary = json.loads((cell / "summary.json").read_text())
    final = json.loads((runs[0] / "metrics.jsonl").read_text().splitlines()[-1])
    assert summary["transitions"] == final["transitions"] == 12
    assert (summary["solved"], summary["tasks"]) == (final["solved"], TASKS)
    assert summary["query_cost"] == final["query_cost"]
    assert summary["wall_s"] is not None and summary["wall_s"] >= 0
    assert summary["eval_s"] >= 0 and summary["cell"] == "main"
    assert summary["commit"] is None or len(summary["commit"]) >= 7
    # the commit is the run's own build (build.json, written when it started), not the
    # adding checkout's: a run made in one checkout and added from another keeps its build
    assert summary["commit_source"] == "run"
    assert summary["commit"] == json.loads((runs[0] / "build.json").read_text())["commit"]
    assert summary["platforms"] == [provenance.platform()]  # whose kernels rounded its fits
    # compacted snapshots: the mean in float16, no entropy; a third of the size or less
    for name in snapshots:
        with np.load(cell / name) as snap, np.load(runs[0] / name) as whole:
            assert "entropy" not in snap.files and snap["mean"].dtype == np.float16
            assert np.abs(snap["mean"] - whole["mean"]).max() < 1e-3
        assert (cell / name).stat().st_size * 2 < (runs[0] / name).stat().st_size
    assert sum(p.stat().st_size for p in cell.rglob("*") if p.is_file()) < 60_000
    assert "1 added" in done.stdout and "1 cell," in done.stdout
    # the same cell again is refused, and replaced when asked
    again = one_line_error(apl_here("results", "add", runs[0], "--results", results))
    assert "already holds this cell" in again and "--replace" in again
    assert apl_here("results", "add", runs[0], "--results", results, "--replace").returncode == 0
    elsewhere = tmp_path / "made-elsewhere"  # a run another checkout made, then resumed
    shutil.copytree(runs[0], elsewhere)
    (elsewhere / "build.json").write_text(json.dumps(
        {"commit": "feedbee", "dirty": False, "started": None,
         "resumed": [{"commit": "c0ffee1", "dirty": True, "at": None}]}
    ))  # fmt: skip
    assert apl_here("results", "add", elsewhere, "--results", results, "--replace").returncode == 0
    summary = json.loads((cell / "summary.json").read_text())
    assert (summary["commit"], summary["commit_dirty"]) == ("c0ffee1", True)
    assert summary["builds"] == ["feedbee", "c0ffee1"]  # started on one, resumed on another
    assert summary["platforms"] == [None, None]  # a build.json from before platforms
    listed = apl_here("results", "list", "--results", results)
    assert "pickplace1d/main/seed0  12 transitions" in listed.stdout


def test_an_unfinished_run_is_refused_naming_what_it_lacks(tmp_path: Path) -> None:
    run_dir = tmp_path / "started"
    config = fast_config()
    run = Run(config, run_dir, build(config, Registry.discover(use_env=False), run_dir))
    run.start()  # evaluated once and checkpointed, but not explored to its end
    error = one_line_error(apl_here("results", "add", run_dir, "--results", tmp_path / "r"))
    assert "is not a finished run" in error and "done: false" in error
    (run_dir / "checkpoint.json").unlink()
    (run_dir / "learned" / "domain.pddl").unlink()
    assert missing(run_dir) == ["learned/domain.pddl", "checkpoint.json"]
    error = one_line_error(apl_here("results", "add", run_dir, "--results", tmp_path / "r"))
    assert "lacks learned/domain.pddl, checkpoint.json" in error
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").rglob("*.json"))


def test_sweep_adds_each_cell_and_skips_it_the_second_time(tmp_path: Path) -> None:
    toml = fast_toml(tmp_path)
    results, out = tmp_path / "results", tmp_path / "sweep"
    args = ["sweep", "--domains", "pickplace1d", "--approaches", "main", "--seeds", "0",
            "--transitions", "12", "--tasks", str(TASKS), "--eval-every", "1", "--config", toml,
            "--workers", "1", "--results", results]  # fmt: skip
    first = apl_here(*args, "--out", out)
    assert first.returncode == 0, first.stderr
    assert "1 done, 0 failed, 1 added to" in first.stdout
    cell = results / "pickplace1d" / "main" / "seed0"
    assert (cell / "summary.json").is_file() and (out / "pickplace1d" / "main" / "seed0").is_dir()
    # a second sweep into a fresh OUT runs nothing: the cell is in the results folder
    second = apl_here(*args, "--out", tmp_path / "again")
    assert second.returncode == 0, second.stderr
    assert "1 cell already in" in second.stderr and "sweep: 0 runs" in second.stderr
    assert not (tmp_path / "again" / "pickplace1d").exists()  # no run started
    (record,) = json.loads((tmp_path / "again" / "sweep.json").read_text())["cells"]
    assert record["action"] == "in results" and record["final"]["transitions"] == 12
    # a results cell with another config is refused, not skipped nor overwritten
    other = [a if a != "12" else "9" for a in args]
    error = one_line_error(apl_here(*other, "--out", tmp_path / "other"))
    assert "holds a run with another config" in error and "transitions: 12 there, 9 now" in error


def test_report_builds_from_the_results_folder(runs: list[Path], tmp_path: Path) -> None:
    results, out = tmp_path / "results", tmp_path / "report"
    for run in runs:
        add(run, results)
    out.mkdir()  # an older report's folder (its summary.md), with a README.md of the user's
    (out / "summary.md").write_text("# Report on 1 run\n")
    (out / "README.md").write_text("kept")
    (out / "noisy_labels.png").write_bytes(b"an older report's figure")
    done = apl_here("report", results, "--out", out)
    assert done.returncode == 0, done.stderr
    assert (out / "README.md").read_text() == "kept" and not (out / "noisy_labels.png").exists()
    summary = (out / "summary.md").read_text()
    assert summary.startswith("# Report on 2 runs\n")
    assert "**Verdict: not enough data: cells missing pickplace1d/ask-all" in summary
    assert (out / "covers.png").stat().st_size > 10_000  # from the compacted snapshots
    rows = read_csv(out / "main_results.csv")
    assert {r["seeds"] for r in rows} == {"2"} and {r["n"] for r in rows} == {"2"}
    for row in rows:
        low, mean, high = float(row["low"]), float(row["mean"]), float(row["high"])
        assert 0 <= low <= mean <= high
        if row["metric"] == "solved":
            assert high <= TASKS
    # two seeds: t(0.975, 1) = 12.7, so the band of a cost that differs between the seeds
    # reaches below 0 unclipped; here it stops at 0
    costs = [r for r in rows if r["metric"] == "query_cost" and float(r["mean"]) > 0]
    assert any(float(r["low"]) == 0.0 for r in costs)
    bars = read_csv(out / "failures.csv")
    assert {r["outcome"] for r in bars} == {"solved", "execution_failures", "planning_failures"}
    for budget in {r["transitions"] for r in bars}:
        total = sum(float(r["mean"]) for r in bars if r["transitions"] == budget)
        assert total == pytest.approx(TASKS)  # every task is one of the three
    table = read_csv(out / "runs.csv")
    assert all(r["elapsed_s"] and float(r["eval_s"]) >= 0 for r in table)
    assert "## Wall time of every cell" in summary


def test_the_loop_s_time_fields_are_read(runs: list[Path], tmp_path: Path) -> None:
    """The loop writes ``eval_s`` and the run's ``elapsed_s`` (older runs wrote ``wall_s``
    for the evaluation's time): the summary and the report use them."""
    run = tmp_path / "run"
    shutil.copytree(runs[0], run)
    lines = [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]
    for i, line in enumerate(lines):
        line["eval_s"] = 2.0
        line["elapsed_s"] = 100.0 * (i + 1)
        line.pop("wall_s", None)
    (run / "metrics.jsonl").write_text("".join(json.dumps(m) + "\n" for m in lines))
    cell = add(run, tmp_path / "results")
    summary = json.loads((cell / "summary.json").read_text())
    assert summary["wall_source"] == "metrics elapsed_s"
    assert summary["wall_s"] == 100.0 * len(lines) and summary["eval_s"] == 2.0 * len(lines)
    assert apl_here("report", cell, "--out", tmp_path / "out").returncode == 0
    (row,) = read_csv(tmp_path / "out" / "runs.csv")
    assert float(row["eval_s"]) == 2.0 * len(lines) and float(row["elapsed_s"]) == 100 * len(lines)
    assert (tmp_path / "out" / "summary.md").read_text().startswith("# Report on 1 run\n")


def test_cell_names_keep_the_ablation_apart() -> None:
    assert cell_name(fast_config()) == "main"
    assert cell_name(fast_config(classifier="mlp")) == "main-mlp"
    assert cell_name(fast_config(approach="glib", label_noise=0.05)) == "glib-label-noise-0.05"
    knn = fast_config(classifier="sklearn:sklearn.neighbors.KNeighborsClassifier")
    assert cell_name(knn) == "main-sklearn_sklearn.neighbors.KNeighborsClassifier"
    # apl's explorers and query policies beyond the paper get cells of their own
    bald = fast_config(query_policy="bald", label_noise=0.1)
    assert cell_name(bald) == "main-query-bald-label-noise-0.1"
    assert cell_name(fast_config(domain="blocks", explorer="hybrid")) == "main-explore-hybrid"
    assert cell_name(fast_config(explorer="lookahead")) == "main"  # main's own explorer
    shared = fast_config(domain="blocks", min_operator_share=0.05)
    assert cell_name(shared) == "main-operator-share-0.05"
    checked = fast_config(domain="blocks", effect_checks=3)
    assert cell_name(checked) == "main-effect-checks-3"
    # Ask Randomly at another rate than the paper's is another cell; the rate is moot where
    # no random queries are asked
    matched = fast_config(approach="ask-randomly", random_query_p=0.13)
    assert cell_name(matched) == "ask-randomly-random-query-p-0.13"
    assert condition(matched) == "ask-randomly (random query p 0.13)"
    assert cell_name(fast_config(approach="ask-randomly")) == "ask-randomly"
    assert cell_name(fast_config(random_query_p=0.13)) == "main"


def test_a_cell_run_before_a_config_key_existed_is_the_same_run(tmp_path: Path) -> None:
    """A key added to the config later counts as its default in an older cell, as it does
    when that run resumes; a key whose value differs still makes another run."""
    config = LearnConfig(transitions=30)
    stored = config.to_json()
    del stored["background_eval"]  # the cells run before the key existed lack it
    (tmp_path / "config.json").write_text(json.dumps(stored))
    assert check_same(tmp_path, config)
    with pytest.raises(ResultsError, match="transitions: 30 there, 40 now"):
        check_same(tmp_path, LearnConfig(transitions=40))
