"""Test-session set-up shared by every test module, and the PickPlace1D fixtures that
several modules use (``domain``, ``demos``; a module of another domain defines its own).

``apl`` commands run under ``PYTHONHASHSEED=0`` and execute themselves again when started
without it (``apl.cli.entry``); the commands the tests start as subprocesses inherit it
from here, so they do not pay for a second start.
"""

from __future__ import annotations

import os

import pytest

from apl.cli.entry import HASH_SEED
from apl.domains.pickplace1d import PickPlace1D
from apl.learner import demonstrations
from apl.learning.dataset import Transition

#: this process's own hash seed, set before it started (this module cannot change it)
_OWN_HASH_SEED = os.environ.get("PYTHONHASHSEED")
os.environ["PYTHONHASHSEED"] = HASH_SEED


@pytest.fixture(scope="module")
def domain() -> PickPlace1D:
    return PickPlace1D()


@pytest.fixture(scope="module")
def demos(domain: PickPlace1D) -> list[Transition]:
    """The scripted demonstrations of 50 demo tasks, seed 0."""
    return demonstrations(domain, 50, 0)


def pytest_report_header() -> str | None:
    """Say so when this process hashes strings with another seed than the commands do: a
    test comparing a run made here with one an ``apl`` command made may then differ."""
    if _OWN_HASH_SEED == HASH_SEED:
        return None
    return (
        f"warning: pytest runs without PYTHONHASHSEED={HASH_SEED} (README.md's command sets "
        "it); in-process runs may differ from apl commands' runs"
    )
