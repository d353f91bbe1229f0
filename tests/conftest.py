"""The PickPlace1D fixtures that several test modules use (``domain``, ``demos``; a module
of another domain defines its own).

No hash seed is set: a run's results do not depend on it
(tests/test_reliability_determinism.py), so the tests' own process and the commands they
start run under whatever ``PYTHONHASHSEED`` each is given, or a random one.
"""

from __future__ import annotations

import pytest

from apl.domains.pickplace1d import PickPlace1D
from apl.learner import demonstrations
from apl.learning.dataset import Transition


@pytest.fixture(scope="module")
def domain() -> PickPlace1D:
    return PickPlace1D()


@pytest.fixture(scope="module")
def demos(domain: PickPlace1D) -> list[Transition]:
    """The scripted demonstrations of 50 demo tasks, seed 0."""
    return demonstrations(domain, 50, 0)
