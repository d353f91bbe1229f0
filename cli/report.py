"""``apl report``: the paper's figures and tables from run and sweep directories."""

from __future__ import annotations

from pathlib import Path

import typer

from .app import app


@app.command()
def report(
    paths: list[Path] = typer.Argument(..., help="Run or sweep directories to read."),
    out: Path = typer.Option(Path("report"), help="Folder for the figures, CSVs and summary.md."),
    formats: str = typer.Option(
        "png",
        "--format",
        help="Figure file formats, comma-separated: png, svg, pdf (svg and pdf are vector).",
    ),
    per_seed: bool = typer.Option(
        False, "--per-seed", help="Draw each seed's line beside the mean instead of the 95% bands."
    ),
) -> None:
    """Write main results, query table, failures, ablation, noise and Covers figures."""
    from apl.report import plots, write_report  # matplotlib and scipy: seconds to import

    written = write_report(paths, out, plots.parse_formats(formats), per_seed)
    for path in written.files:
        typer.echo(f"  {path}", err=True)
    typer.echo(f"{len(written.files)} files; summary in {written.summary}")
