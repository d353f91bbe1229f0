"""``apl plugins``: what is installed or dropped in, and whether each one imports."""

from __future__ import annotations

from pathlib import Path

import typer

from apl.registry import GROUPS

from .app import app
from .common import PluginsOption, registry


@app.command("plugins")
def list_plugins(plugins: list[Path] = PluginsOption) -> None:
    """List the planners, classifiers, domains, explorers and query policies found.

    Each plugin that is broken (a file that fails to import, a name that cannot be
    registered, a registered plugin whose module fails to import) is also one
    ``apl: error:`` line on stderr, and the command then exits with code 2.
    """
    reg = registry(plugins)
    errors = [f"plugin {source} {why}" for source, why in reg.broken.items()]
    for group in GROUPS:
        typer.echo(f"{group}:")
        report = reg.check_all(group)
        for name in reg.names(group):
            status = "" if report[name] == "ok" else f"  BROKEN: {report[name]}"
            typer.echo(f"  {name:<16}{reg.sources[group][name]}{status}")
            if report[name] != "ok":
                errors.append(report[name])
    for source, why in reg.broken.items():
        typer.echo(f"broken: plugin {source} {why}")
    for error in errors:
        typer.echo(f"apl: error: {error}", err=True)
    if errors:
        raise typer.Exit(2)
