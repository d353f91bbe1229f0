"""Classifier plugins that misbehave in the middle of a run stop it cleanly and resumably.

The plugin is a drop-in file (``--plugins DIR``) that behaves until it is fitted on more
than 8 rows, which happens after the first exploration episode; then it raises in
``fit``, returns NaN or the wrong shape, or never returns from ``fit``. In each case
``apl learn`` stops with exit code 2 and one line naming the plugin and the fault, the
run directory holds its last complete checkpoint (it loads, and metrics.jsonl has exactly
the lines it counts), and once the plugin file is fixed ``apl learn --resume`` finishes
the run, identical to a run that had the fixed plugin from the start.

"Never returns" is bounded by the ``fit_timeout`` config key: the guard interrupts a fit
that runs past it (apl/timelimit.py), so the run stops instead of hanging.
"""

from __future__ import annotations

import json
import shutil
import threading
import time
from pathlib import Path

import pytest
from reliability_support import (
    FAST_ARGS,
    apl_here,
    fast_toml,
    metrics,
    one_line_error,
    temporaries,
)

from apl import checkpoint as ckpt
from apl.domains.pickplace1d import PickPlace1D
from apl.timelimit import TimeLimitExceeded, time_limit

PLUGIN = '''\
import time

import numpy as np

import apl.registry

MODE = "{mode}"


@apl.registry.plugin("classifiers", "flaky")
class Flaky:
    """P(true) is the training set's share of positives; misbehaves past 8 rows."""

    def __init__(self, seed=0):
        self.seed = seed

    def fit(self, X, y):
        self.p_, self.bad_ = float(np.mean(y)), len(X) > 8
        if self.bad_ and MODE == "raises":
            raise RuntimeError("the flaky plugin broke")
        if self.bad_ and MODE == "hangs":
            time.sleep(1000)
        return self

    def predict_proba(self, X):
        if self.bad_ and MODE == "nan":
            return np.full((len(X), 2), np.nan)
        if self.bad_ and MODE == "shape":
            return np.full(len(X), 0.5)
        return np.tile([1.0 - self.p_, self.p_], (len(X), 1))
'''

#: mode -> what the error line says after naming the plugin
FAULTS = {
    "raises": "fit raised RuntimeError: the flaky plugin broke",
    "nan": "predict_proba returned NaN or inf",
    "shape": "predict_proba returned shape (",
    "hangs": "fit on 18 rows did not finish within fit_timeout = 1 s and was stopped",
}


def _learn(folder: Path, plugins: Path, run_dir: Path) -> list[str]:
    toml = fast_toml(folder, extra="fit_timeout = 1\n", ensemble=False)
    return [*FAST_ARGS, "--config", str(toml), "--out", str(run_dir),
            "--plugins", str(plugins), "--classifier", "flaky"]  # fmt: skip


def _plugin(folder: Path, mode: str) -> Path:
    folder.mkdir(exist_ok=True)
    (folder / "flaky.py").write_text(PLUGIN.format(mode=mode))
    return folder


@pytest.fixture(scope="module")
def good_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run with a plugin that never misbehaves."""
    folder = tmp_path_factory.mktemp("good")
    run_dir = folder / "run"
    result = apl_here("learn", *_learn(folder, _plugin(folder / "plugins", "good"), run_dir))
    assert result.returncode == 0, result.stderr
    return run_dir


@pytest.mark.parametrize("mode", list(FAULTS))
def test_a_misbehaving_plugin_stops_the_run_resumably(
    good_run: Path, tmp_path: Path, mode: str
) -> None:
    run_dir = tmp_path / "run"
    plugins = _plugin(tmp_path / "plugins", mode)
    error = one_line_error(apl_here("learn", *_learn(tmp_path, plugins, run_dir)))
    assert "classifier plugin 'flaky': " + FAULTS[mode] in error, error

    checkpoint = ckpt.load(run_dir / "checkpoint.json", PickPlace1D())
    assert checkpoint.progress.episode >= 0 and not checkpoint.progress.done
    assert len(metrics(run_dir)) == checkpoint.progress.metrics_lines
    assert not temporaries(run_dir)

    _plugin(plugins, "good")  # the plugin's author fixes it
    # the run recorded its plugin folder (RUN/plugins.json): --trust-run loads it again
    resumed = apl_here("learn", "--resume", run_dir, "--trust-run", "--json")
    assert resumed.returncode == 0, resumed.stderr
    assert json.loads(resumed.stdout)["done"] is True
    assert metrics(run_dir) == metrics(good_run)


def test_plan_run_finds_the_drop_in_plugin_the_run_was_made_with(
    good_run: Path, tmp_path: Path
) -> None:
    """With --trust-run, or with --plugins naming the folder; not by itself (a run folder
    runs no code unless told); a --plugins folder given now wins over the recorded one."""
    folder = (good_run.parent / "plugins").resolve()
    assert json.loads((good_run / "plugins.json").read_text()) == {"folders": [str(folder)]}
    refused = one_line_error(apl_here("plan", "--run", good_run, "--tasks", "1"))
    assert f"pass --trust-run (or --plugins {folder})" in refused, refused
    for given in (["--trust-run"], ["--plugins", str(folder)]):
        planned = apl_here("plan", "--run", good_run, "--tasks", "1", "--json", *given)
        assert planned.returncode == 0, planned.stderr
    assert json.loads(planned.stdout)["tasks"] == 1
    fixed = _plugin(tmp_path / "fixed", "raises")  # a different flaky.py, given now
    refused = one_line_error(apl_here("plan", "--run", good_run, "--plugins", fixed))
    assert "the flaky plugin broke" in refused, refused


def test_a_run_whose_plugin_folder_is_gone_names_it(good_run: Path, tmp_path: Path) -> None:
    run_dir = Path(shutil.copytree(good_run, tmp_path / "run"))
    gone = tmp_path / "moved-away"
    (run_dir / "plugins.json").write_text(json.dumps({"folders": [str(gone)]}))
    before = {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}
    for args in (["plan", "--run", run_dir], ["learn", "--resume", run_dir]):
        error = one_line_error(apl_here(*args, "--trust-run"))
        assert f"{run_dir / 'plugins.json'}: plugin folder {gone}, " in error, error
        assert "is gone" in error and "--plugins" in error
    assert {p: p.read_bytes() for p in run_dir.rglob("*") if p.is_file()} == before


def test_the_time_limit_also_stops_a_block_in_another_thread() -> None:
    """A sweep's runs train in Dask worker threads, where no signal can reach them."""
    outcome: dict[str, BaseException | None] = {}

    def spin(limit: float, seconds: float) -> None:
        try:
            with time_limit(limit):
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    pass
            time.sleep(0.3)  # a limit that expired with its block must not fire here
            outcome[f"{limit}/{seconds}"] = None
        except BaseException as err:  # what the thread saw is the result
            outcome[f"{limit}/{seconds}"] = err

    for limit, seconds in ((0.2, 30.0), (1.0, 0.1)):
        worker = threading.Thread(target=spin, args=(limit, seconds))
        start = time.monotonic()
        worker.start()
        worker.join(timeout=30)
        assert not worker.is_alive()
        if seconds > limit:  # stopped well before its 30 s block would end, however busy
            assert time.monotonic() - start < 15
    stopped = outcome["0.2/30.0"]
    assert isinstance(stopped, TimeLimitExceeded)
    assert str(stopped) == "did not finish within 0.2 s"
    assert outcome["1.0/0.1"] is None
