"""Named presets of config keys: ``profile = "authors"`` runs the authors' code's choices.

apl's defaults follow the paper where it is explicit and the authors' code
(predicators' ``interactive_learning``) where it is silent, departing only where a
measured failure forced it; docs/deviations.md registers each departure. The ``authors``
profile takes the authors' side of every departure that is an option, so one key turns
a run into the closest apl has to theirs.

A profile is a bottom layer: :meth:`apl.config.LearnConfig.from_mapping` puts its keys
under the keys a mapping gives (a TOML file's, the command line's), so a key given beside
the profile wins, and an option table (``classifier_options``, ``domain_options``) is
merged key by key. Its domain options depend on the domain, since each domain has its own.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

#: the authors' query threshold: 0.05 bits (their entropy is base 2), in apl's nats
AUTHORS_ALPHA = 0.05 * math.log(2)

#: the authors' settings of apl's run keys (docs/deviations.md gives each item)
_AUTHORS: dict[str, Any] = {
    "alpha": AUTHORS_ALPHA,  # item 6a
    # items 3 and 7: members differ by initialisation only, each on every row (the
    # paper's runs set mlp_classifier_balance_data off, item 8, and scale a column only
    # where its range exceeds 1, apl's min_scale, item 9); Adam at 1e-3 for up to
    # 100,000 steps with a patience of 5,000
    "classifier_options": {
        "bootstrap": False,
        "solver": "adam",
        "max_iter": 100_000,
        "patience": 5_000,
        "tol": 0.0,
        "relational": False,  # item 6e: the arguments' features only
    },
    # item 4: an episode is one plan of at most max_horizon steps, from one of 50 tasks
    "episode_end": "plan",
    "explore_tasks": 50,
    "repeated_objects": True,  # item 6b
    "lookahead_atoms": "true",  # item 6c
    "retrain_every": 10,  # item 6d
    # samplers: one initialisation per fit, every fit from scratch (docs/deviations.md)
    "sampler_restarts": 1,
    "sampler_warm_iterations": 0,
}

#: per domain, the authors' domain options beyond apl's defaults
_AUTHORS_DOMAIN_OPTIONS: dict[str, dict[str, Any]] = {
    "blocks": {"robot_pose": "fixed"},  # item 10
    "two_rooms": {"controllers": "authors"},  # item 11
}

PROFILES = ("authors",)


def profile_keys(name: str, domain: str) -> dict[str, Any]:
    """The keys profile ``name`` sets for a run in ``domain``."""
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    keys = {k: dict(v) if isinstance(v, Mapping) else v for k, v in _AUTHORS.items()}
    options = _AUTHORS_DOMAIN_OPTIONS.get(domain)
    if options:
        keys["domain_options"] = dict(options)
    return keys


def under(preset: Mapping[str, Any], given: Mapping[str, Any]) -> dict[str, Any]:
    """``given`` over ``preset``: a given key wins; option tables merge key by key."""
    merged = dict(preset)
    for key, value in given.items():
        below = merged.get(key)
        if isinstance(below, Mapping) and isinstance(value, Mapping):
            merged[key] = {**below, **value}
        else:
            merged[key] = value
    return merged
