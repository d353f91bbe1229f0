"""What every subcommand shares: the plugin registry, errors as one line, progress output."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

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


class _Null:
    def write(self, _: str) -> int:
        return 0

    def flush(self) -> None:
        return None

    def isatty(self) -> bool:
        return False
