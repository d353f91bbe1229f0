"""``apl pddl-compare``: learned operators read against the domain's reference operators."""

from __future__ import annotations

from pathlib import Path

import typer

from .app import app
from .common import PluginsOption, fail, registry
from .options import plugin_choice


@app.command("pddl-compare")
def pddl_compare(
    run: Path | None = typer.Option(
        None, "--run", help="Compare this learning run's operators (RUN/learned/domain.pddl)."
    ),
    file: Path | None = typer.Option(
        None, "--file", help="Compare the operators of this PDDL domain file (an edited one)."
    ),
    domain: str | None = typer.Option(
        None, **plugin_choice("domains", "With --file: the domain whose vocabulary it uses")
    ),
    plugins: list[Path] = PluginsOption,
) -> None:
    """Pair learned operators with the reference ones they equal up to renaming; list what differs.

    What differs: missing or extra parameters, preconditions and effects, and operators
    with no counterpart.
    """
    from apl.domain import Domain
    from apl.loop import read_checked, read_learned_domain
    from apl.pddl.compare import compare
    from apl.pddl.reader import read_domain, read_domain_file
    from apl.rundir import RunDir

    if (run is None) == (file is None):
        fail("give exactly one of --run RUN (learned operators) or --file FILE (a PDDL domain)")
    if run is not None and domain is not None:
        fail("--domain goes with --file; a run's config.json names its domain")
    if file is not None and domain is None:
        fail("--file needs --domain: the domain whose types, predicates and controllers it uses")
    reg = registry(plugins)
    config = None if run is None else read_checked(run)[0]
    name = domain if config is None else config.domain
    dom: Domain = reg.create("domains", str(name))
    types, predicates, controllers = dom.types, dom.predicates, dom.controllers
    if run is not None and config is not None:
        where = RunDir(run).learned_domain
        text = read_learned_domain(run, config, reg).decode("utf-8")
        learned = read_domain(
            text, types=types, predicates=predicates, controllers=controllers, source=str(where)
        )
    elif file is not None:
        where = file
        learned = read_domain_file(
            file, types=types, predicates=predicates, controllers=controllers
        )
    reference = dom.reference_operators()
    dom.close()
    typer.echo(f"{where} against the reference operators of {name}:")
    for line in compare(learned, reference).describe():
        typer.echo(line)
