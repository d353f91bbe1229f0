"""``apl sweep`` on a real Dask cluster, a worker killed mid-run, and ``apl report`` on it.

A scheduler and two workers are started as separate processes (``dask scheduler``,
``dask worker --no-nanny --nthreads 1``), the sweep is submitted with ``--scheduler``, and
one worker is SIGKILLed while its run is between checkpoints. Every run must still end,
the killed one resumed by the other worker, and each must equal the same run made alone,
in this process, without Dask. Then the sweep is run again on a local cluster, with a
domain that fails: the finished runs are skipped and the failures reported. Every
process started here is killed by a finalizer, whatever the test's outcome. The tests on
the cluster take about 2 minutes together and are in the slow tier (``pytest -m slow``).
"""

from __future__ import annotations

import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from distributed import Client

from apl.config import LearnConfig
from apl.owned import mark
from apl.runlock import RUN
from apl.sweep import SweepError, expand, parse_list, parse_seeds, run_cell

APL = [sys.executable, "-m", "apl.cli.main"]
DASK = str(Path(sys.executable).parent / "dask")
#: a budget that keeps a run to seconds: 4 episodes of 3 transitions, small models
TINY = """
demos = 5
transitions = 12
eval_tasks = 3
sampler_iterations = 50
min_operator_data = 1
max_trajs = 10
[classifier_options]
n_members = 3
max_iter = 200
patience = 50
"""
CELLS = [(approach, seed) for approach in ("main", "ask-all") for seed in (0, 1)]
BROKEN = """
from apl.registry import plugin


@plugin("domains", "broken")
class Broken:
    def __init__(self, **options):
        raise RuntimeError("this domain is broken on purpose")
"""


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


class Processes:
    """Processes in their own sessions, each killed with its group at the end."""

    def __init__(self, logs: Path) -> None:
        self.logs = logs
        self.started: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, args: list[str], **env: str) -> subprocess.Popen[bytes]:
        log = (self.logs / f"{name}.log").open("wb")
        proc = subprocess.Popen(
            args,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            env={**os.environ, "OMP_NUM_THREADS": "1", **env},
        )
        self.started[name] = proc
        return proc

    def kill(self, name: str) -> None:
        proc = self.started[name]
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)

    def kill_all(self) -> None:
        for name in self.started:
            self.kill(name)


@pytest.fixture(scope="module")
def procs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Processes]:
    procs = Processes(tmp_path_factory.mktemp("logs"))
    try:
        yield procs
    finally:
        procs.kill_all()


@pytest.fixture(scope="module")
def scheduler(procs: Processes) -> Iterator[str]:
    """A scheduler and two one-thread workers, each its own process."""
    address = f"tcp://127.0.0.1:{free_port()}"
    # one task per one-thread worker: the others wait on the scheduler, so the test
    # knows which run each worker is executing
    saturation = {"DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0"}
    procs.start(
        "scheduler",
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1],
         "--no-dashboard"],
        **saturation,
    )  # fmt: skip
    for name in ("w0", "w1"):
        procs.start(
            name, [DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--name", name]
        )
    with Client(address, timeout="60s") as client:
        client.wait_for_workers(2, timeout=120)
    yield address


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("config") / "tiny.toml"
    path.write_text(TINY)
    return path


def sweep_args(
    out: Path,
    config: Path,
    *extra: str,
    domains: str = "pickplace1d",
    approaches: str = "main,ask-all",
    seeds: str = "0-1",
) -> list[str]:
    return [*APL, "sweep", "--domains", domains, "--approaches", approaches, "--seeds", seeds,
            "--config", str(config), "--out", str(out), *extra]  # fmt: skip


def kill_a_worker_mid_run(procs: Processes, address: str, out: Path, timeout: float) -> str:
    """SIGKILL w0 once its run has checkpointed an episode and is not done; the run's name."""
    deadline = time.monotonic() + timeout
    with Client(address, timeout="30s") as client:
        while time.monotonic() < deadline:
            workers = client.scheduler_info()["workers"]
            (w0,) = [a for a, w in workers.items() if w["name"] == "w0"]
            for key in client.processing(workers=[w0]).get(w0, ()):
                run = str(key).split(":")[1]
                checkpoint = out / run / "checkpoint.json"
                if checkpoint.exists():
                    progress = json.loads(checkpoint.read_text())["progress"]
                    if progress["episode"] >= 1 and not progress["done"]:
                        procs.kill("w0")
                        return run
            time.sleep(0.1)
    pytest.fail("worker w0 never ran a run between checkpoints")


#: a run by itself in a fresh interpreter (its config as JSON, then its folder)
_ALONE = """
import json, sys
from pathlib import Path
from apl.config import LearnConfig
from apl.loop import Run, build
from apl.registry import Registry
config = LearnConfig.from_mapping(json.loads(sys.argv[1]))
run_dir = Path(sys.argv[2])
parts = build(config, Registry.discover([]), run_dir)
run = Run(config, run_dir, parts)
run.start()
run.explore()
parts.domain.close()
"""


def run_alone(config: LearnConfig, run_dir: Path) -> None:
    """The run alone, without Dask, in a fresh interpreter as a sweep's worker is one."""
    script = [sys.executable, "-c", _ALONE, json.dumps(config.to_json()), str(run_dir)]
    subprocess.run(script, check=True)


def metrics_without_wall(run_dir: Path) -> list[dict[str, Any]]:
    lines = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    return [{k: v for k, v in m.items() if k not in ("eval_s", "elapsed_s")} for m in lines]


def snapshots(run_dir: Path) -> dict[str, dict[str, np.ndarray]]:
    out = {}
    for path in sorted((run_dir / "snapshots").glob("*.npz")):
        with np.load(path, allow_pickle=False) as data:
            out[path.name] = {k: data[k] for k in data.files}
    return out


@pytest.fixture(scope="module")
def swept(
    procs: Processes, scheduler: str, tiny_config: Path, tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Any]:
    """The sweep through the scheduler, with w0 killed mid-run, and the same runs alone."""
    out = tmp_path_factory.mktemp("sweep")
    sweep = procs.start("sweep", sweep_args(out, tiny_config, "--scheduler", scheduler))
    killed = kill_a_worker_mid_run(procs, scheduler, out, timeout=240)
    alone = tmp_path_factory.mktemp("alone")  # runs alone while the surviving worker works
    base = LearnConfig.from_toml(tiny_config)
    for approach, seed in CELLS:
        run_alone(base.replace(approach=approach, seed=seed), alone / approach / f"seed{seed}")
    assert sweep.wait(timeout=300) == 0, (procs.logs / "sweep.log").read_text()
    return {"out": out, "killed": killed, "alone": alone}


@pytest.mark.slow
def test_a_killed_worker_s_run_resumes_and_every_run_equals_its_run_alone(
    swept: dict[str, Any],
) -> None:
    out, alone = swept["out"], swept["alone"]
    summary = json.loads((out / "sweep.json").read_text())
    assert summary["counts"] == {"done": 4, "failed": 0}
    actions = {c["run"]: c["action"] for c in summary["cells"]}
    assert actions[swept["killed"]] == "resumed", actions
    for approach, seed in CELLS:
        run = out / "pickplace1d" / approach / f"seed{seed}"
        reference = alone / approach / f"seed{seed}"
        assert json.loads((run / "checkpoint.json").read_text())["progress"]["done"]
        assert metrics_without_wall(run) == metrics_without_wall(reference), run
        ours, theirs = snapshots(run), snapshots(reference)
        assert sorted(ours) == ["Covers_ep0000.npz", "Covers_ep0001.npz", "Covers_ep0002.npz"]
        assert sorted(ours) == sorted(theirs)
        for name in ours:
            for key, value in ours[name].items():
                np.testing.assert_array_equal(value, theirs[name][key], err_msg=f"{name} {key}")


@pytest.mark.slow
def test_a_run_stops_at_its_checkpoint_when_its_sweep_stops(
    procs: Processes, scheduler: str, swept: dict[str, Any], tiny_config: Path, tmp_path: Path
) -> None:
    """Dask cannot interrupt a task: without a check the orphaned run would go on writing."""
    out = tmp_path / "stopped"
    args = sweep_args(out, tiny_config, "--scheduler", scheduler, approaches="main", seeds="0")
    procs.start("stopped-sweep", args)
    checkpoint = out / "pickplace1d" / "main" / "seed0" / "checkpoint.json"
    deadline = time.monotonic() + 180
    while not (checkpoint.exists() and json.loads(checkpoint.read_text())["progress"]["episode"]):
        assert time.monotonic() < deadline, "the run never reached its first episode"
        time.sleep(0.1)
    procs.kill("stopped-sweep")
    deadline = time.monotonic() + 180  # a wait of its own, not what the first one left
    with Client(scheduler, timeout="30s") as client:
        # the tasks each worker holds, executing or cancelled (a lambda: pickled by value)
        def held() -> bool:
            return any(client.run(lambda dask_worker: len(dask_worker.state.tasks)).values())

        while held():  # until the cancelled run has returned
            assert time.monotonic() < deadline, "the orphaned run did not stop"
            time.sleep(0.2)
    progress = json.loads(checkpoint.read_text())["progress"]
    assert not progress["done"] and progress["episode"] < 4
    time.sleep(2)
    assert json.loads(checkpoint.read_text())["progress"] == progress  # nothing writes it now
    result = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    (cell,) = json.loads((out / "sweep.json").read_text())["cells"]
    assert cell["action"] == "resumed"
    reference = swept["alone"] / "main" / "seed0"
    assert metrics_without_wall(checkpoint.parent) == metrics_without_wall(reference)


@pytest.mark.slow
def test_rerun_skips_finished_runs_and_reports_failures(
    swept: dict[str, Any], tiny_config: Path, tmp_path: Path
) -> None:
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "broken.py").write_text(BROKEN)
    args = sweep_args(
        swept["out"], tiny_config, "--workers", "2", "--plugins", str(plugins),
        domains="pickplace1d,broken",
    )  # fmt: skip
    result = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert result.returncode == 1, result.stderr
    cells = json.loads((swept["out"] / "sweep.json").read_text())["cells"]
    assert len(cells) == 8
    for cell in cells:
        if cell["domain"] == "pickplace1d":
            assert (cell["status"], cell["action"]) == ("done", "skipped")
            assert cell["final"]["transitions"] == 12
        else:
            assert cell["status"] == "failed"
            assert cell["error"] == "RuntimeError: this domain is broken on purpose"
            assert "Traceback" in cell["traceback"]
    assert "failed broken/main/seed0: RuntimeError" in result.stderr


@pytest.mark.slow
def test_report_on_the_sweep_writes_every_figure(
    swept: dict[str, Any], tiny_config: Path, tmp_path: Path
) -> None:
    variants = tmp_path / "variants"  # one run each for the appendix figures
    base = LearnConfig.from_toml(tiny_config)
    mlp = base.replace(classifier="mlp", classifier_options={"max_iter": 200, "patience": 50})
    for name, config in (
        ("mlp", mlp),
        ("labels", base.replace(label_noise=0.05)),
        ("transitions", base.replace(transition_noise=0.015)),
    ):
        record = run_cell(config.to_json(), str(variants / name), [])
        assert record["status"] == "done", record
    out = tmp_path / "report"
    args = [*APL, "report", str(swept["out"]), str(variants), "--out", str(out)]
    result = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    for figure in ("main_results", "failures", "ensemble_ablation", "noisy_transitions",
                   "noisy_labels", "covers"):  # fmt: skip
        assert (out / f"{figure}.png").stat().st_size > 10_000, figure
        assert (out / f"{figure}.csv").exists(), figure
    assert (out / "summary.md").exists() and (out / "query_percentages.md").exists()
    with (out / "main_results.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    for approach in ("main", "ask-all"):
        runs = [swept["out"] / "pickplace1d" / approach / f"seed{s}" for s in (0, 1)]
        series = [metrics_without_wall(r) for r in runs]
        for metric in ("solved", "query_cost"):
            mine = [r for r in rows if r["condition"] == approach and r["metric"] == metric]
            assert [float(r["transitions"]) for r in mine] == [0, 3, 6, 9, 12]
            for row, *evals in zip(mine, *series, strict=True):
                assert all(e["transitions"] == float(row["transitions"]) for e in evals)
                expected = np.mean([e[metric] for e in evals])
                assert float(row["mean"]) == pytest.approx(expected)
    with (out / "query_percentages.csv").open() as handle:
        table = {r["predicate"]: int(r["queries"]) for r in csv.DictReader(handle)}
    finals = [metrics_without_wall(swept["out"] / "pickplace1d" / "main" / f"seed{s}")[-1]
              for s in (0, 1)]  # fmt: skip
    for pred, queries in table.items():
        assert queries == sum(f["queries_per_predicate"].get(pred, 0) for f in finals)


def test_grid_names_and_seeds_are_checked(tiny_config: Path, tmp_path: Path) -> None:
    assert parse_seeds("0-2,5") == [0, 1, 2, 5]
    for bad in ("3-1", "a", "1,1", "-1"):
        with pytest.raises(SweepError):
            parse_seeds(bad)
    for bad in ("../x", "a/b", ".hidden", "a\\b", ""):
        with pytest.raises(SweepError):
            parse_list("domain", bad)
    base = LearnConfig.from_toml(tiny_config).to_json()
    (cell,) = expand(["pickplace1d"], ["main"], [0], base, tmp_path)
    cell.run_dir.mkdir(parents=True)
    mark(cell.run_dir, RUN)  # a run folder apl made, stopped before its first checkpoint
    (cell.run_dir / "config.json").write_text(json.dumps(cell.config.to_json()))
    assert expand(["pickplace1d"], ["main"], [0], base, tmp_path) == [cell]
    older = cell.config.to_json()
    del older["background_eval"]  # a run made before the key existed: its default holds
    (cell.run_dir / "config.json").write_text(json.dumps(older))
    assert expand(["pickplace1d"], ["main"], [0], base, tmp_path) == [cell]
    with pytest.raises(SweepError, match="transitions: 12 there, 30 now"):
        expand(["pickplace1d"], ["main"], [0], {**base, "transitions": 30}, tmp_path)
    with pytest.raises(SweepError, match="unknown approach"):
        expand(["pickplace1d"], ["mine"], [0], base, tmp_path)


def test_a_logged_sweep_shows_its_runs_advancing_between_changes_of_counts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Off a terminal, the live view writes a line when the counts change, and otherwise
    at most one a minute while the running runs' transitions grow: a log of an hour-long
    cell once read "1 running (0 transitions)" for the whole hour."""
    from apl.sweep import Status
    from cli.sweep import _LiveView

    now = [0.0]
    view = _LiveView(tty=False, every_s=60.0, clock=lambda: now[0])
    for t, running, transitions in [
        (0, 1, 0),  # first: written
        (10, 1, 30),  # advanced, but within the minute: not written
        (70, 1, 60),  # a minute on and advanced: written
        (80, 1, 60),
        (200, 1, 60),  # a minute on but not advanced: not written
        (201, 0, 0),  # counts changed: written at once
    ]:
        now[0] = t
        done = 1 - running
        view(Status(total=1, done=done, running=running, transitions=transitions))
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(" [")[0] for line in lines] == [
        "runs: 0/1 done, 1 running (0 transitions), 0 failed, 0 waiting",
        "runs: 0/1 done, 1 running (60 transitions), 0 failed, 0 waiting",
        "runs: 1/1 done, 0 running (0 transitions), 0 failed, 0 waiting",
    ]
