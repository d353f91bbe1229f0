"""Crash safety: ``apl learn`` killed with SIGKILL at random moments resumes to the same run.

A reference run goes uninterrupted. Each trial starts the same run, kills it with SIGKILL
at a random moment (seeded) after the run has begun writing its directory, checks that
every file the kill left is complete (it parses, and the checkpoint loads), resumes it with
``apl learn --resume``, and compares the result with the reference: equal ``metrics.jsonl``
(but for ``eval_s`` and ``elapsed_s``, which are seconds), equal checkpoint (but for its
``elapsed_s``), learned PDDL and snapshots, and no temporary file anywhere, for 10 kills.

Two tests below pin the cases a random kill only rarely hits: a write killed midway (its
temporary file is left behind) and a kill between a metrics line and its checkpoint.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from reliability_support import (
    APL,
    FAST_ARGS,
    apl,
    apl_here,
    fast_config,
    fast_toml,
    learn_in_process,
    metrics,
    temporaries,
)

from apl import checkpoint as ckpt
from apl import provenance
from apl.domains.pickplace1d import PickPlace1D
from apl.loop import Run, build
from apl.owned import mark
from apl.registry import Registry
from apl.rundir import RunDir
from apl.runlock import RUN

#: the seed of the kill moments, so a failure can be replayed
SEED = 8


def _files(run_dir: Path) -> dict[str, bytes | dict[str, np.ndarray]]:
    """Every file of a run by relative path: bytes, or the arrays of a snapshot.

    Snapshots are compared by their arrays: a zip archive records its write time.
    """
    out: dict[str, bytes | dict[str, np.ndarray]] = {}
    owner = {RunDir(run_dir).lock, RunDir(run_dir).marker}  # who owns it, not what ran
    for path in sorted(p for p in run_dir.rglob("*") if p.is_file() and p not in owner):
        name = str(path.relative_to(run_dir))
        if path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                out[name] = {k: data[k] for k in data.files}
        elif name == "checkpoint.json":  # compared but for the seconds the run worked
            data = json.loads(path.read_text())
            data["progress"].pop("elapsed_s")
            data.pop("sha256")  # of the content, seconds included
            out[name] = json.dumps(data, sort_keys=True).encode()
        elif name == "build.json":  # which build ran, not what it computed: the start's
            out[name] = str(json.loads(path.read_text())["commit"]).encode()  # (resumes add theirs)
        elif name not in ("metrics.jsonl", "log.txt"):  # metrics: compared without times
            out[name] = path.read_bytes()  # the log: timestamps, and a killed run's lines
    return out


def _assert_same_files(
    files: dict[str, bytes | dict[str, np.ndarray]],
    expected: dict[str, bytes | dict[str, np.ndarray]],
) -> None:
    assert files.keys() == expected.keys()
    for name, content in files.items():
        want = expected[name]
        if isinstance(content, dict):
            assert isinstance(want, dict) and content.keys() == want.keys(), name
            for key, array in content.items():
                np.testing.assert_array_equal(array, want[key], err_msg=f"{name}: {key}")
        else:
            assert content == want, name


def _assert_same_run(run_dir: Path, reference: Reference) -> None:
    assert not temporaries(run_dir)
    assert metrics(run_dir) == reference.metrics
    _assert_same_files(_files(run_dir), reference.files)


@dataclass
class Reference:
    metrics: list[dict[str, object]]
    files: dict[str, bytes | dict[str, np.ndarray]]
    #: seconds from config.json's appearance to the process's exit: the span kills fall in
    span: float


def _start(run_dir: Path, toml: Path) -> tuple[subprocess.Popen[bytes], float]:
    """Start the fast run; return the process once config.json exists, and that moment."""
    proc = subprocess.Popen(
        [*APL, "learn", *FAST_ARGS, "--config", str(toml), "--out", str(run_dir)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    while not (run_dir / "config.json").exists():
        if proc.poll() is not None:
            raise AssertionError(proc.stderr.read().decode() if proc.stderr else "no stderr")
        time.sleep(0.01)
    return proc, time.monotonic()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Reference:
    """The uninterrupted run, made in this process (equal to ``apl learn``'s: runs are
    deterministic, and the restart test below compares the two)."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    began = time.monotonic()
    learn_in_process(run_dir)
    return Reference(metrics(run_dir), _files(run_dir), time.monotonic() - began)


@dataclass
class Kill:
    """What one kill left: where the run was, and how many unfinished writes."""

    delay: float
    episode: int | None  # the checkpoint's episode; None: killed before the first one
    temporaries: int


def _kill_and_check(run_dir: Path, toml: Path, delay: float) -> Kill | None:
    """Kill the run ``delay`` s after config.json appears; None when it finished first."""
    proc, began = _start(run_dir, toml)
    time.sleep(max(0.0, began + delay - time.monotonic()))
    if proc.poll() is not None:
        proc.communicate()
        return None
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    # every complete file is whole: the kill left the previous version, never half of one
    json.loads((run_dir / "config.json").read_text())
    if (run_dir / "metrics.jsonl").exists():
        for line in (run_dir / "metrics.jsonl").read_text().splitlines():
            json.loads(line)
    episode = None
    if (run_dir / "checkpoint.json").exists():
        episode = ckpt.load(run_dir / "checkpoint.json", PickPlace1D()).progress.episode
    return Kill(delay, episode, len(temporaries(run_dir)))


def _trial(folder: Path, toml: Path, reference: Reference, delay: float) -> Kill:
    """Kill after ``delay`` s (sooner, if the run outran it), resume, compare."""
    run_dir = folder / "run"
    kill = _kill_and_check(run_dir, toml, delay)
    while kill is None:  # this attempt finished before its kill: try again, killing sooner
        delay /= 2
        run_dir = run_dir / "again"
        kill = _kill_and_check(run_dir, toml, delay)
    resumed = apl("learn", "--resume", run_dir, "--json")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    assert json.loads(resumed.stdout)["done"] is True
    _assert_same_run(run_dir, reference)
    return kill


def _kill_resume_compare(folder: Path, reference: Reference, n: int, seed: int) -> list[Kill]:
    """``n`` trials, as many at once as there are cores, with seeded kill moments."""
    toml = fast_toml(folder)
    delays = np.random.default_rng(seed).uniform(0.0, reference.span, n)
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        futures = [
            pool.submit(_trial, folder / f"trial{i}", toml, reference, float(delay))
            for i, delay in enumerate(delays)
        ]
        kills = [future.result() for future in futures]
    print(f"kills survived: {len(kills)}", *kills, sep="\n  ")
    return kills


@pytest.mark.slow  # about 2 minutes; the default tier keeps the pinned kills below
def test_ten_kills_each_resume_to_the_uninterrupted_run(
    reference: Reference, tmp_path: Path
) -> None:
    assert len(_kill_resume_compare(tmp_path, reference, 10, SEED)) == 10


def test_a_write_killed_midway_leaves_a_temporary_that_resume_removes(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    learn_in_process(run_dir, max_episodes=2)
    finished = _files(run_dir)
    # what a process killed inside atomic_write_bytes leaves: a part-written temporary
    for name in ("checkpoint.json", "learned/domain.pddl", "metrics.jsonl"):
        (run_dir / name).with_name(f".{Path(name).name}.k1ll3d_x.tmp").write_text('{"trunc')
    config = fast_config(max_episodes=2)
    run = Run(config, run_dir, build(config, Registry.discover(use_env=False), run_dir))
    run.resume()
    assert not temporaries(run_dir)
    _assert_same_files(_files(run_dir), finished)


def test_a_resume_on_another_platform_says_so_and_records_both(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    run_dir = tmp_path / "run"
    learn_in_process(run_dir, max_episodes=2)
    build_json = run_dir / "build.json"
    recorded = json.loads(build_json.read_text())
    assert recorded["platform"] == provenance.platform() and recorded["cpu"]
    recorded["platform"] = "GenuineIntel/AVX2/Haswell"  # as if it began on another machine
    build_json.write_text(json.dumps(recorded))
    config = fast_config(max_episodes=2)
    run = Run(config, run_dir, build(config, Registry.discover(use_env=False), run_dir))
    with caplog.at_level(logging.WARNING, logger="apl"):
        run.resume()
    assert "started on platform GenuineIntel/AVX2/Haswell" in caplog.text
    assert "will not equal an uninterrupted run" in caplog.text
    resumed = json.loads(build_json.read_text())
    platforms = provenance.per_part(resumed, "platform")
    assert platforms == ["GenuineIntel/AVX2/Haswell", provenance.platform()]


def test_a_restart_drops_the_metrics_line_of_a_run_killed_before_its_checkpoint(
    reference: Reference, tmp_path: Path
) -> None:
    """Killed after writing the first metrics line, before the first checkpoint: the next
    attempt starts over (``--resume`` does, from config.json) and must not keep that line."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    mark(run_dir, RUN)  # the first file apl writes in a new run folder
    (run_dir / "config.json").write_text(json.dumps(fast_config().to_json()))
    (run_dir / "metrics.jsonl").write_text(json.dumps({"episode": 0, "stale": True}) + "\n")
    resumed = apl_here("learn", "--resume", run_dir, "--json")
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    _assert_same_run(run_dir, reference)


class _Stop(Exception):
    """Raised from the progress hook: the run stops right after a checkpoint."""


@pytest.mark.parametrize(
    "noise",
    [
        {},
        {"label_noise": 0.2},
        {"transition_noise": 0.02},
        {"approach": "glib"},
        {"approach": "ask-randomly"},
        {"domain": "two_rooms", "transitions": 24},  # horizon 8: three episodes
    ],
    ids=["noiseless", "label-noise", "transition-noise", "glib", "ask-randomly", "two-rooms"],
)  # fmt: skip
def test_a_run_stopped_after_any_episode_resumes_exactly(
    tmp_path: Path, noise: dict[str, float]
) -> None:
    """Every random generator a run draws from is in its checkpoint, whatever the noise."""
    registry = Registry.discover(use_env=False)
    whole = learn_in_process(tmp_path / "whole", registry, **noise)
    config = whole.config

    def stop_after_episode_2(summary: dict[str, object]) -> None:
        if summary["episode"] == 2:
            raise _Stop

    run_dir = tmp_path / "stopped"
    first = Run(config, run_dir, build(config, registry, run_dir))
    first.start()
    with pytest.raises(_Stop):
        first.explore(on_progress=stop_after_episode_2)
    resumed = Run(config, run_dir, build(config, registry, run_dir))
    resumed.resume()
    resumed.explore()
    assert metrics(run_dir) == metrics(tmp_path / "whole")
    _assert_same_files(_files(run_dir), _files(tmp_path / "whole"))
