"""Nothing hangs on what a user gives, and no plugin ends a command without a word.

A huge count (tasks, a task's index, transitions), an input that never ends (``/dev/zero``,
a FIFO nobody writes), a plugin file whose import never returns, calls ``os._exit`` or
prints, and a planner binary that does not exist: each is refused or reported in one line
with exit code 2, at once, before any work.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest
from reliability_support import APL, apl_here, learn_in_process, one_line_error

from apl import registry as registry_module
from apl.config import MAX_TASKS

HUGE = "1000000000000000"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["plan", "--oracle", "--tasks", HUGE], "Invalid value for '--tasks'"),
        (["render", "--task", "99999999", "--out", "x.png"], "Invalid value for '--task'"),
        (["learn", "--tasks", HUGE], f"eval_tasks must be at most {MAX_TASKS:,}"),
        (["learn", "--transitions", HUGE], "transitions must be at most 10,000,000"),
    ],
)
def test_a_huge_count_is_refused_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, args: list[str], message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    error = one_line_error(apl_here(*args))
    assert message in error, error
    assert not list(tmp_path.iterdir())


def test_a_huge_count_in_a_runs_config_is_refused_naming_it(tmp_path: Path) -> None:
    run = tmp_path / "run"
    learn_in_process(run)
    config = run / "config.json"
    config.write_text(json.dumps({**json.loads(config.read_text()), "demos": int(HUGE)}))
    for args in (["plan", "--run", run, "--tasks", "1"], ["learn", "--resume", run]):
        error = one_line_error(apl_here(*args))
        assert str(config) in error and "demos must be at most" in error, error


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "fifo"
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("what", ["/dev/zero", "fifo", "folder"])
def test_an_input_that_is_not_a_file_is_refused_without_reading_it(
    tmp_path: Path, fifo: Path, what: str
) -> None:
    """``--config`` and ``--domain-file`` at a device, a FIFO no one writes or a folder."""
    path = {"/dev/zero": Path("/dev/zero"), "fifo": fifo, "folder": tmp_path}[what]
    kind = {"/dev/zero": "a device", "fifo": "a FIFO", "folder": "a folder"}[what]
    error = one_line_error(apl_here("learn", "--config", path, "--out", tmp_path / "run"))
    assert f"{path}: is {kind}; give a file" in error, error
    run = tmp_path / "learned"
    learn_in_process(run)
    error = one_line_error(apl_here("plan", "--run", run, "--domain-file", path, "--tasks", "1"))
    assert f"{path}: is {kind}; give a file" in error, error


def test_a_config_nested_too_deep_for_the_toml_parser_is_one_line(tmp_path: Path) -> None:
    config = tmp_path / "deep.toml"
    config.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    error = one_line_error(apl_here("learn", "--config", config, "--out", tmp_path / "run"))
    assert f"{config}: not a config: its values nest too deep" in error, error


def _plugin_folder(tmp_path: Path, body: str) -> Path:
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "bad.py").write_text(body)
    return folder


def test_a_plugin_whose_import_never_ends_is_reported_broken(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(registry_module, "IMPORT_LIMIT_S", 1.0)
    folder = _plugin_folder(tmp_path, "while True:\n    pass\n")
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 2
    assert "bad.py failed to import: TimeLimitExceeded: did not finish within 1 s" in result.stderr


@pytest.mark.parametrize("how", ["--plugins", "APL_PLUGIN_PATH"])
def test_a_plugin_that_calls_os_exit_at_import_does_not_end_apl(tmp_path: Path, how: str) -> None:
    """In real processes: were ``os._exit`` to run, it would end apl with exit 0 and no
    output. A command that does not use the plugin does its work; ``apl plugins`` reports
    the file broken, exit 2."""
    folder = _plugin_folder(tmp_path, "import os\nos._exit(0)\n")
    env = {**os.environ, "APL_PLUGIN_PATH": str(folder)} if how != "--plugins" else None
    given = ["--plugins", str(folder)] if how == "--plugins" else []

    def apl_process(*args: str) -> subprocess.CompletedProcess[str]:
        command = [*APL, *args, *given]
        return subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)

    planned = apl_process("plan", "--oracle", "--tasks", "1", "--json")
    assert planned.returncode == 0, planned.stderr[-2000:]
    assert json.loads(planned.stdout)["tasks"] == 1
    listed = apl_process("plugins")
    assert listed.returncode == 2
    assert "bad.py failed to import: SystemExit: os._exit(0) called while importing" in (
        listed.stderr
    )


def test_a_plugin_that_prints_at_import_leaves_json_output_whole(tmp_path: Path) -> None:
    folder = _plugin_folder(tmp_path, "print('hello from a plugin')\n")
    result = apl_here("plan", "--oracle", "--tasks", "1", "--json", "--plugins", folder)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["tasks"] == 1
    assert "hello from a plugin" in result.stderr


def test_a_missing_planner_binary_fails_before_the_first_task(tmp_path: Path) -> None:
    assert shutil.which("nosuchtool") is None
    command = "nosuchtool {domain} {problem} {plan}"
    for args in (
        ["plan", "--oracle", "--tasks", "2", "--planner", "command"],
        ["learn", "--planner", "command", "--out", str(tmp_path / "run")],
    ):
        error = one_line_error(apl_here(*args, "--planner-command", command))
        assert "cannot run 'nosuchtool' (not found on PATH)" in error, error
    assert not (tmp_path / "run").exists()
