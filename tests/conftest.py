"""Test-session set-up shared by every test module.

``apl`` commands run under ``PYTHONHASHSEED=0`` and execute themselves again when started
without it (``apl.cli.entry``); the commands the tests start as subprocesses inherit it
from here, so they do not pay for a second start.
"""

from __future__ import annotations

import os

from apl.cli.entry import HASH_SEED

#: this process's own hash seed, set before it started (this module cannot change it)
_OWN_HASH_SEED = os.environ.get("PYTHONHASHSEED")
os.environ["PYTHONHASHSEED"] = HASH_SEED


def pytest_report_header() -> str | None:
    """Say so when this process hashes strings with another seed than the commands do: a
    test comparing a run made here with one an ``apl`` command made may then differ."""
    if _OWN_HASH_SEED == HASH_SEED:
        return None
    return (
        f"warning: pytest runs without PYTHONHASHSEED={HASH_SEED} (README.md's command sets "
        "it); in-process runs may differ from apl commands' runs"
    )
