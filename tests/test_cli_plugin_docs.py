"""A first classifier plugin written from docs/plugins.md alone: the
function form with the documented signature, options from ``classifier_options``, the
files of a plugin folder, ``apl plugins`` on a broken file, a run that finds its plugin
folder again, and the documented way to run ``check_classifier`` on a registered plugin."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest
from reliability_support import apl_here, one_line_error

ROOT = Path(__file__).parents[1]

#: a nearest-centroid classifier, registered through the documented function form
PLUGIN = """
import numpy as np

import apl.registry


class Centroids:
    def __init__(self, spread: float = 1.0, seed: int = 0) -> None:
        self.spread = spread
        self.seed = seed

    def fit(self, X, y):
        self.means_ = np.stack([X[y == label].mean(axis=0) for label in (0, 1)])
        return self

    def predict_proba(self, X):
        if X.shape[1] != self.means_.shape[1]:
            raise ValueError(f"fitted on {self.means_.shape[1]} features, got {X.shape[1]}")
        d = ((X[:, None, :] - self.means_[None]) ** 2).sum(axis=2) / self.spread
        w = np.exp(-(d - d.min(axis=1, keepdims=True)))
        return w / w.sum(axis=1, keepdims=True)


@apl.registry.plugin("classifiers", "centroids")
def make(*, seed: int = 0, **options):
    return Centroids(seed=seed, **options)
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    (tmp_path / "plugins").mkdir()
    (tmp_path / "plugins" / "first.py").write_text(PLUGIN)
    return tmp_path / "plugins"


def test_plugins_lists_it_and_exits_2_on_a_broken_file(folder: Path) -> None:
    assert apl_here("plugins", "--plugins", folder).returncode == 0
    (folder / "_broken.py").write_text("raise SystemExit('not today')\n")
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 2
    assert re.search(r"centroids\s+file .*first\.py", result.stdout)
    (line,) = result.stderr.splitlines()
    assert line.startswith("apl: error: plugin file ") and "_broken.py" in line
    assert "SystemExit: not today" in line


def test_the_documented_check_runs() -> None:
    text = (ROOT / "docs" / "plugins.md").read_text()
    (snippet,) = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if ".create(" in b]
    here = Path.cwd()
    os.chdir(ROOT)  # the snippet names examples/plugins, as a user in the repository would
    try:
        exec(snippet, {})
    finally:
        os.chdir(here)


def test_a_run_takes_its_options_and_finds_its_folder_again(folder: Path, tmp_path: Path) -> None:
    config = tmp_path / "run.toml"
    config.write_text(
        'classifier = "centroids"\ndemos = 3\nsampler_iterations = 20\n\n'
        "[classifier_options]\nspread = 0.5\n"
    )
    args = ("--transitions", "0", "--tasks", "1", "--json")
    result = apl_here(
        "learn", "--plugins", folder, "--config", config, "--out", tmp_path / "run", *args
    )
    assert result.returncode == 0, result.stderr
    run = tmp_path / "run"
    assert json.loads((run / "config.json").read_text())["classifier_options"] == {"spread": 0.5}
    recorded = json.loads((run / "plugins.json").read_text())["folders"]
    assert recorded == [str(folder.resolve())]
    planned = apl_here("plan", "--run", run, "--tasks", "1", "--trust-run", "--json")
    assert planned.returncode == 0, planned.stderr
    config.write_text(config.read_text().replace("spread", "sprad"))
    bad = ("--config", config, "--out", tmp_path / "bad", *args)
    error = one_line_error(apl_here("learn", "--plugins", folder, *bad))
    assert "classifier plugin 'centroids' rejected its options" in error and "sprad" in error
