"""What the reliability tests share: a fast learning config, the ``apl`` command, checks.

Most tests run the ``apl`` command through :func:`apl_here`: the console script's own
``main()`` (argument parsing, one-line errors, exit codes) in the test's process, because
starting a fresh interpreter costs about 5 s here (torch, dask, scipy and matplotlib are
imported by every command). Tests whose point is the process itself (a SIGKILL, what is on
``sys.path``) use :func:`apl`, a real subprocess. A learning run here is small (12
transitions, 3 evaluation tasks, 5 demonstrations, two ensemble members trained for 100
steps) so that one takes a few seconds; its learned models are poor, which none of these
tests cares about.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tomllib
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from apl.cli.main import main
from apl.config import LearnConfig
from apl.loop import Run, build
from apl.registry import Registry

APL = [sys.executable, "-m", "apl.cli.main"]

#: the learning config of every run these tests make, as TOML: the keys, then the
#: ensemble's options (left out for runs with another classifier plugin)
FAST_KEYS = """\
demos = 5
max_trajs = 10
sampler_iterations = 50
min_operator_data = 2
timeout = 2.0
"""
ENSEMBLE_OPTIONS = """
[classifier_options]
max_iter = 100
n_members = 2
"""

#: the options that go with the fast config on the command line
FAST_ARGS = ["--transitions", "12", "--tasks", "3", "--eval-every", "1", "--json"]


def fast_toml(folder: Path, extra: str = "", ensemble: bool = True) -> Path:
    """The fast config as a TOML file in ``folder``, with ``extra`` keys."""
    path = folder / "fast.toml"
    path.write_text(FAST_KEYS + extra + (ENSEMBLE_OPTIONS if ensemble else ""))
    return path


def fast_config(**changes: Any) -> LearnConfig:
    """The fast config with FAST_ARGS' values, for runs made in the test's own process."""
    data = tomllib.loads(FAST_KEYS + ENSEMBLE_OPTIONS)
    data.update(transitions=12, eval_tasks=3, eval_every=1)
    return LearnConfig.from_mapping({**data, **changes})


def learn_in_process(run_dir: Path, registry: Registry | None = None, **changes: Any) -> Run:
    """A whole fast run, in this process (no interpreter start-up to pay)."""
    config = fast_config(**changes)
    registry = registry or Registry.discover(use_env=False)
    run = Run(config, run_dir, build(config, registry, run_dir))
    run.start()
    run.explore()
    return run


def apl(
    *args: str | Path,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    timeout: float = 300,
) -> subprocess.CompletedProcess[str]:
    """Run ``apl ARGS`` to its end; drop-in plugins come only from what ``args`` name."""
    full_env = {k: v for k, v in os.environ.items() if k != "APL_PLUGIN_PATH"}
    full_env.update(env or {})
    return subprocess.run(
        [*APL, *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=full_env,
    )


@dataclass
class Result:
    """What a command gave: its exit code and its output."""

    returncode: int
    stdout: str
    stderr: str


def apl_here(*args: str | Path, env: dict[str, str] | None = None) -> Result:
    """Run ``apl ARGS`` through the console script's ``main()`` in this process, with no
    ``APL_PLUGIN_PATH`` but what ``env`` sets."""
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as patch, redirect_stdout(out), redirect_stderr(err):
        patch.setattr(sys, "argv", ["apl", *map(str, args)])
        patch.delenv("APL_PLUGIN_PATH", raising=False)
        for key, value in (env or {}).items():
            patch.setenv(key, value)
        try:
            main()
            code = 0
        except SystemExit as done:
            code = done.code if isinstance(done.code, int) else int(done.code is not None)
    return Result(code, out.getvalue(), err.getvalue())


def one_line_error(result: Result | subprocess.CompletedProcess[str]) -> str:
    """The single ``apl: error: ...`` line of a refused command (exit code 2, no traceback)."""
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr[-2000:]
    assert lines[0].startswith("apl: error: "), lines[0]
    return lines[0]


def metrics(run_dir: Path) -> list[dict[str, Any]]:
    """The run's metrics lines without ``eval_s`` and ``elapsed_s``, the seconds."""
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    times = ("eval_s", "elapsed_s")
    return [{k: v for k, v in json.loads(line).items() if k not in times} for line in lines]


def temporaries(folder: Path) -> list[Path]:
    """Every file under ``folder`` named as apl.io names a temporary: ``.*.tmp``."""
    return sorted(p for p in folder.rglob(".*.tmp"))
