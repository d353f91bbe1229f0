"""``apl results``: put finished runs into the results folder that accumulates in git."""

from __future__ import annotations

from pathlib import Path

import typer

from .app import app

results_app = typer.Typer(
    help="The results folder: one cell per (domain, approach, seed), kept in git.",
    no_args_is_help=True,
)
app.add_typer(results_app, name="results")

ResultsOption = typer.Option(Path("results"), "--results", help="The results folder.")


@results_app.command("add")
def add(
    runs: list[Path] = typer.Argument(..., help="Finished run directories."),
    results: Path = ResultsOption,
    replace: bool = typer.Option(False, help="Overwrite a cell that is already there."),
) -> None:
    """Copy each finished run's small files into RESULTS/<domain>/<cell>/seed<k>/."""
    from apl import results as store  # imports the loop (torch): seconds

    for run in runs:
        cell = store.add(run, results, replace=replace)
        typer.echo(f"  {run} -> {cell}", err=True)
    total = store.size(results)
    cells = f"{total.cells} cell{'' if total.cells == 1 else 's'}"
    typer.echo(f"{len(runs)} added; {results}: {cells}, {total.bytes / 1e6:.2f} MB")


@results_app.command("list")
def list_cells(results: Path = ResultsOption) -> None:
    """One line per cell: domain/cell/seed, transitions, solved, query cost, wall time."""
    import json

    if not results.is_dir():
        raise FileNotFoundError(f"{results} does not exist; add runs with `apl results add`")
    cells = sorted(results.rglob("summary.json"))
    for path in cells:
        s = json.loads(path.read_text())
        wall = "?" if s.get("wall_s") is None else f"{s['wall_s'] / 60:.1f} min"
        typer.echo(
            f"{path.parent.relative_to(results)}  {s['transitions']} transitions  "
            f"{s['solved']}/{s['tasks']} solved  query cost {s['query_cost']}  {wall}"
        )
    total_bytes = sum(p.stat().st_size for p in results.rglob("*") if p.is_file())
    typer.echo(f"{len(cells)} cell{'' if len(cells) == 1 else 's'}, {total_bytes / 1e6:.2f} MB")
