"""What every subcommand shares: the plugin registry, errors as one line, progress output."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any, TextIO

import typer

from apl.registry import Registry

PluginsOption = typer.Option(
    None, "--plugins", help="Folder of drop-in plugin .py files (repeatable)."
)


TrustRunOption = typer.Option(
    False,
    "--trust-run",
    help="Run the code the run's config.json names (its recorded plugin folders, a "
    "classifier module outside scikit-learn, a command planner): only for a run you trust.",
)


def registry(plugin_dirs: list[Path] | None) -> Registry:
    return Registry.discover(plugin_dirs or [])


def fail(message: str, code: int = 2) -> None:
    """Print one line naming what is wrong and exit non-zero."""
    typer.echo(f"apl: error: {message}", err=True)
    raise typer.Exit(code)


def progress(label: str, total: int, quiet: bool) -> Any:
    """A progress bar on stderr (a no-op when ``quiet`` or stderr is not a terminal)."""
    stream: Any = _Null() if quiet else sys.stderr
    return typer.progressbar(length=total, label=label, file=stream)


#: characters of the bar a terminal gets before each progress line
BAR_WIDTH = 10


class ProgressLines:
    """A long command's progress as one line per step on ``stream`` (stderr by default).

    On a terminal the latest line is redrawn in place after a bar of ``done`` steps of
    ``total``; a line too wide for the terminal drops the bar first, then is cut to fit.
    Elsewhere (a log, CI) every line is printed as it comes, without the bar. With
    ``quiet`` nothing is printed."""

    def __init__(self, total: int, quiet: bool = False, stream: TextIO | None = None) -> None:
        self.total = total
        self.stream = None if quiet else stream or sys.stderr
        self.tty = self.stream is not None and self.stream.isatty()
        self.drawn = False

    def show(self, line: str, done: int) -> None:
        """Show ``line`` with ``done`` of the ``total`` steps taken."""
        if self.stream is None:
            return
        if not self.tty:
            self._write(line + "\n")
            return
        filled = round(BAR_WIDTH * min(done / self.total, 1.0)) if self.total > 0 else BAR_WIDTH
        text = f"[{'#' * filled}{'-' * (BAR_WIDTH - filled)}] {line}"
        width = shutil.get_terminal_size().columns - 1  # the last column would wrap
        if len(text) > width:
            text = line if len(line) <= width else line[: width - 1] + "\N{HORIZONTAL ELLIPSIS}"
        self._write("\r\x1b[2K" + text)
        self.drawn = True

    def end(self, line: str) -> None:
        """Print the closing ``line`` below the bar (on a terminal, the bar stays)."""
        if self.stream is not None:
            self._write(("\n" if self.drawn else "") + line + "\n")
            self.drawn = False

    def _write(self, text: str) -> None:
        assert self.stream is not None
        self.stream.write(text)
        self.stream.flush()


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        return None

    def isatty(self) -> bool:
        return False
