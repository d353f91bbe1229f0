"""The ``apl`` console script's first step: fix Python's string hashing, then run the app.

The order in which Python iterates over a set of strings depends on the process's hash
seed, which is random unless ``PYTHONHASHSEED`` is set, and planning iterates over sets:
pyperplan's grounding orders the ground actions by them, which decides how A* breaks
ties between equally good plans. So the same learned models planned in three processes
solved 2, 3 and 2 of 20 PickPlace1D tasks (seed 3, demonstrations only), and two runs of
one config started together wrote different metrics. Every ``apl`` command therefore runs
with ``PYTHONHASHSEED=0``: started without it, the command executes itself again with it,
before anything heavy is imported (a few milliseconds). Processes it starts (evaluation
children, a sweep's local workers) inherit it; remote Dask workers must be started with
it too (docs/scaling.md).
"""

from __future__ import annotations

import os
import sys

#: the hash seed every apl command runs under
HASH_SEED = "0"


def run() -> None:
    """Re-execute under ``PYTHONHASHSEED=0`` if needed, then run :func:`apl.cli.main.main`."""
    if os.environ.get("PYTHONHASHSEED") != HASH_SEED:
        env = {**os.environ, "PYTHONHASHSEED": HASH_SEED}
        os.execve(sys.executable, sys.orig_argv, env)
    from apl.cli.main import main

    main()


if __name__ == "__main__":
    run()
