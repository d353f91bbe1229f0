"""The typer application every ``apl`` subcommand registers on, and its own options."""

from __future__ import annotations

import importlib.metadata

import typer

from .quiet import quiet_third_party

app = typer.Typer(
    name="apl",
    help="Active predicate learning for bilevel planning.",
    no_args_is_help=True,
    context_settings={"help_option_names": ["-h", "--help"]},
    pretty_exceptions_enable=False,
)


def _print_version(given: bool) -> None:
    if given:
        typer.echo(f"apl {importlib.metadata.version('apl')}")
        raise typer.Exit()


@app.callback()
def _options(
    version: bool = typer.Option(
        False,
        "--version",
        is_eager=True,
        callback=_print_version,
        help="Print apl's version and exit.",
    ),
    verbose: bool = typer.Option(
        False,
        "--verbose",
        help="Show what third-party libraries print: PyBullet's banner, unified-planning's "
        "warnings (before the command: apl --verbose plan ...).",
    ),
) -> None:
    if not verbose:
        quiet_third_party()
