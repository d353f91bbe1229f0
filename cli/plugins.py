"""``apl plugins``: what is installed or dropped in, and whether each one imports."""

from __future__ import annotations

from pathlib import Path

import typer

from apl.registry import GROUPS

from .app import app
from .common import PluginsOption, registry


@app.command("plugins")
def list_plugins(plugins: list[Path] = PluginsOption) -> None:
    """List the planners, classifiers, domains, explorers and query policies found."""
    reg = registry(plugins)
    for group in GROUPS:
        typer.echo(f"{group}:")
        report = reg.check_all(group)
        for name in reg.names(group):
            status = "" if report[name] == "ok" else f"  BROKEN: {report[name]}"
            typer.echo(f"  {name:<16}{reg.sources[group][name]}{status}")
    for source, err in reg.broken.get("?", {}).items():
        typer.echo(f"broken plugin {source}: {err}")
