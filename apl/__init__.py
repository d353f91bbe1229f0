"""apl: active predicate learning for bilevel planning (Li & Silver, CoLLAs 2023).

The Python API, imported on first use so that ``import apl`` stays cheap (torch, PyBullet
and Gymnasium load only when a function that needs them is called):

* :func:`learn` runs the active learning loop into a run directory, as ``apl learn`` does;
* :func:`load_run` rebuilds a run's learned models: a :class:`LearnedRun` to plan with;
* :func:`make` builds a domain's Gymnasium environment (:class:`DomainEnv`).

README.md's "From Python" section shows them in use.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from apl.config import LearnConfig

if TYPE_CHECKING:
    from apl.api import LearnedRun, learn, load_run
    from apl.gym import DomainEnv, make

__all__ = ["DomainEnv", "LearnConfig", "LearnedRun", "learn", "load_run", "make"]

#: each lazily imported name and the module that defines it
_LAZY = {
    "learn": "apl.api",
    "load_run": "apl.api",
    "LearnedRun": "apl.api",
    "make": "apl.gym",
    "DomainEnv": "apl.gym",
}


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module 'apl' has no attribute {name!r}")
    return getattr(import_module(_LAZY[name]), name)
