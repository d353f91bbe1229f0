"""A plugin file whose import fails, however it fails, is named, and never ends apl silently.

Drop-in plugin files are other people's code. Whatever one raises at import (an ordinary
exception, ``sys.exit(0)``, ``KeyboardInterrupt``, ``GeneratorExit``, its own
``BaseException`` subclass) is recorded as that file's fault: ``apl plugins`` lists it and
exits 2 with one ``apl: error:`` line per broken file, the well-behaved plugins beside it
still load, and a command that asks for a name no plugin registered says, in its one line,
which plugin files failed and why. Only a Ctrl-C the user really presses during an import
still interrupts apl.
"""

from __future__ import annotations

import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
from reliability_support import apl_here, one_line_error

GOOD = """\
import apl.registry
from apl.plugins.classifiers.forest import RandomForest


@apl.registry.plugin("classifiers", "goodclf")
class Good(RandomForest):
    pass
"""

#: file stem -> (its module body, what the error line says about it)
BROKEN = {
    "exits0": ("import sys\nsys.exit(0)\n", "SystemExit: 0"),
    "exits3": ("raise SystemExit(3)\n", "SystemExit: 3"),
    "interrupts": ("raise KeyboardInterrupt\n", "KeyboardInterrupt"),
    "divides": ("1 / 0\n", "ZeroDivisionError: division by zero"),
    "generator": ("raise GeneratorExit('closed\\nover two lines')\n", "GeneratorExit: closed over"),
    "own": (
        "class Boom(BaseException):\n    pass\n\nraise Boom('its own kind')\n",
        "Boom: its own kind",
    ),
}


def _folder(tmp_path: Path, *stems: str) -> Path:
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "good.py").write_text(GOOD)
    for stem in stems:
        (folder / f"{stem}.py").write_text(
            "import apl.registry\n\n"
            f"@apl.registry.plugin('classifiers', '{stem}clf')\nclass Mine:\n    pass\n\n"
            + BROKEN[stem][0]
        )
    return folder


def test_apl_plugins_names_every_broken_file_and_exits_2(tmp_path: Path) -> None:
    folder = _folder(tmp_path, *BROKEN)
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 2, result.stderr
    assert "goodclf" in result.stdout  # the file beside the broken ones still loads
    lines = result.stderr.strip().splitlines()
    assert len(lines) == len(BROKEN), result.stderr
    for stem, (_, error) in BROKEN.items():
        (line,) = [line for line in lines if str(folder / f"{stem}.py") in line]
        assert line.startswith("apl: error: plugin file ") and "failed to import" in line
        assert error in line, line
        assert f"{stem}clf" not in result.stdout  # nothing of a broken file is registered


@pytest.mark.parametrize(
    "args",
    [
        ["learn", "--classifier", "boomclf"],
        ["learn", "--planner", "boomplan"],
        ["plan", "--oracle", "--planner", "boomplan"],
    ],
    ids=["learn-classifier", "learn-planner", "plan-planner"],
)
@pytest.mark.parametrize("stem", ["divides", "exits0", "interrupts"])
def test_an_unknown_name_names_the_plugin_files_that_failed(
    tmp_path: Path, args: list[str], stem: str
) -> None:
    """Where ``boomclf`` may be what the broken file would have registered."""
    folder = _folder(tmp_path, stem)
    out = tmp_path / "run"
    extra = ["--out", out] if args[0] == "learn" else []
    error = one_line_error(apl_here(*args, "--plugins", folder, *extra))
    kind = "classifier" if "--classifier" in args else "planner"
    assert f"unknown {kind} '{args[-1]}'" in error, error
    assert f"plugin file {folder / f'{stem}.py'} failed to import: {BROKEN[stem][1]}" in error
    assert not out.exists()


@pytest.fixture
def ctrl_c_interrupts() -> Iterator[None]:
    """SIGINT raises KeyboardInterrupt, as in a terminal. A suite started in the background
    by a shell without job control (``pytest &``) runs with SIGINT ignored, which apl
    rightly keeps: then there is no Ctrl-C to test."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.usefixtures("ctrl_c_interrupts")
def test_a_real_ctrl_c_during_a_plugin_import_still_interrupts(tmp_path: Path) -> None:
    """The user's SIGINT arrives while a plugin file is importing: apl stops with its
    interrupted line (exit 130); the plugin is not blamed for it."""
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "slow.py").write_text(
        "import os, signal, time\nos.kill(os.getpid(), signal.SIGINT)\ntime.sleep(30)\n"
    )
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 130, result.stderr
    assert result.stderr.strip().splitlines() == [
        "apl: interrupted; what was saved is kept (resume a run with --resume RUN)"
    ]
