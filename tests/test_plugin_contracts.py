"""A run holds its explorer and query policy to the contracts their checkers test: a query
that repeats an atom or asks about one that is not of the state, an action out of its
controller's bounds, and an exception inside a plugin's call each stop ``apl learn`` with
one line naming the plugin (and the call), the traceback in the run's log.txt and its last
checkpoint kept."""

from __future__ import annotations

from pathlib import Path

import pytest
from reliability_support import apl_here, fast_toml, one_line_error

#: drop-in explorers and query policies, each breaking one rule
PLUGINS = '''
import apl.registry
from apl.explore.explorers import random_action
from apl.structs import Action, GroundAtom, Object


@apl.registry.plugin("query_policies", "twice")
def twice(*, context):
    return lambda state, atoms, interpretation, rng: list(atoms[:1]) * 2


@apl.registry.plugin("query_policies", "stray")
def stray(*, context):
    def ask(state, atoms, interpretation, rng):
        ghosts = tuple(Object("ghost", o.type) for o in atoms[0].objects)
        return [GroundAtom(atoms[0].predicate, ghosts)]

    return ask


@apl.registry.plugin("query_policies", "broken")
def broken(*, context):
    def ask(state, atoms, interpretation, rng):
        raise RuntimeError("the policy broke")

    return ask


class Wild:
    """Random actions pushed past their controller's bounds."""

    def __init__(self, *, context):
        self.controllers = context.controllers

    def start(self, state, models, rng):
        return None

    def next_action(self, state, rng):
        action = random_action(self.controllers, state, rng)
        return Action(action.controller, action.objects, tuple(p + 5.0 for p in action.params))


@apl.registry.plugin("explorers", "wild")
def wild(*, context):
    return Wild(context=context)


@apl.registry.plugin("explorers", "boom")
class Boom(Wild):
    def next_action(self, state, rng):
        return 1 / 0
'''


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    plugins = tmp_path_factory.mktemp("contracts")
    (plugins / "rule_breakers.py").write_text(PLUGINS)
    return plugins


@pytest.mark.parametrize(
    ("explorer", "policy", "expected", "traceback"),
    [
        ("random", "twice",
         "query policy plugin 'twice': asked about an atom twice in one state: Covers(b0, t0)",
         False),
        ("random", "stray",
         "query policy plugin 'stray': asked about atoms it was not offered (not of the state): "
         "Covers(ghost, ghost)", False),
        ("wild", "none", "explorer plugin 'wild': PickPlace(; [", False),
        ("boom", "none",
         "explorer plugin 'boom': next_action raised ZeroDivisionError: division by zero", True),
        ("random", "broken",
         "query policy plugin 'broken': __call__ raised RuntimeError: the policy broke", True),
    ],
)  # fmt: skip
def test_a_plugin_breaking_its_contract_stops_the_run_in_one_line(
    folder: Path, tmp_path: Path, explorer: str, policy: str, expected: str, traceback: bool
) -> None:
    run = tmp_path / "run"
    result = apl_here(
        "learn", "--plugins", folder, "--explorer", explorer, "--query-policy", policy,
        "--config", fast_toml(tmp_path), "--transitions", "6", "--tasks", "1", "--out", run,
        "--json",
    )  # fmt: skip
    error = one_line_error(result)
    assert expected in error, error
    if explorer == "wild":
        assert "is outside [0.0, 1.0]" in error, error
    log = (run / "log.txt").read_text()
    assert f"the run stopped: {expected}" in log
    if traceback:  # the plugin's own frame, where its author looks
        assert "Traceback (most recent call last)" in log and "rule_breakers.py" in log, log
    assert (run / "checkpoint.json").is_file()  # the run's last checkpoint, to resume from
