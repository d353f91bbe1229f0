"""``apl validate``: whether a plan solves a PDDL problem, and which step fails."""

from __future__ import annotations

from pathlib import Path

import typer

from .app import app

#: the exit code of a plan that is not valid (2 is a usage or input error)
INVALID = 1


@app.command()
def validate(
    domain: Path = typer.Option(..., "--domain", help="The PDDL domain file."),
    problem: Path = typer.Option(..., "--problem", help="The PDDL problem file."),
    plan: Path = typer.Option(
        ..., "--plan", help="The plan: one (action arg ...) step a line, as apl plan writes it."
    ),
) -> None:
    """Validate a plan with unified-planning's validator: valid, or which step fails and why.

    An invalid plan exits with code 1; a file that cannot be read or parsed with code 2.
    """
    from apl.pddl.validate import validate as check

    verdict = check(domain, problem, plan)
    typer.echo(verdict.message)
    if not verdict.valid:
        raise typer.Exit(INVALID)
