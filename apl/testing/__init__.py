"""Public conformance checks for plugin authors, in the spirit of scikit-learn's check_estimator.

Each check runs small named sub-checks and raises an AssertionError naming the one that
failed. Imported lazily so that checking a planner does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_CHECKS = {
    "check_planner": "apl.testing.planners",
    "check_classifier": "apl.testing.classifiers",
    "check_domain": "apl.testing.domains",
    "check_explorer": "apl.testing.exploration",
    "check_query_policy": "apl.testing.exploration",
}

__all__ = sorted(_CHECKS)


def __getattr__(name: str) -> Any:
    if name in _CHECKS:
        return getattr(importlib.import_module(_CHECKS[name]), name)
    raise AttributeError(f"module 'apl.testing' has no attribute {name!r}")
