"""The ``apl`` console script's first step: run :func:`apl.cli.main.main`.

``pyproject.toml``'s script and ``python -m apl.cli.main`` both start here. No environment
variable changes a command's results: planning breaks ties between equally good plans in
an order that does not depend on Python's hash seed
(:mod:`apl.plugins.planners.pyperplan_planner`), so a command, a sweep's worker and the
Python API give the same run whatever ``PYTHONHASHSEED`` each has.
"""

from __future__ import annotations


def run() -> None:
    """Run :func:`apl.cli.main.main`."""
    from apl.cli.main import main

    main()


if __name__ == "__main__":
    run()
