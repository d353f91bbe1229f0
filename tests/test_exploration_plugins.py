"""Explorers and query policies are plugins: every registered one passes its conformance
check, the checks catch what they promise to, the approaches name registered plugins, and
a drop-in explorer and query policy written from docs/plugins.md alone are used by
``apl learn --explorer NAME --query-policy NAME``."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reliability_support import apl_here, fast_toml, metrics, one_line_error

from apl.config import APPROACHES
from apl.explore.explorers import ExplorerContext, Lookahead, lookahead
from apl.explore.query import QueryContext
from apl.learning.interpretation import LearnedInterpretation
from apl.learning.models import Models
from apl.registry import Registry
from apl.structs import Action, GroundAtom, State
from apl.testing import check_explorer, check_query_policy

ROOT = Path(__file__).parents[1]
REGISTRY = Registry.discover(use_env=False)


@pytest.mark.parametrize("name", REGISTRY.names("explorers"))
def test_every_registered_explorer_passes_check_explorer(name: str) -> None:
    check_explorer(REGISTRY.load("explorers", name))


@pytest.mark.parametrize("name", REGISTRY.names("query_policies"))
def test_every_registered_query_policy_passes_check_query_policy(name: str) -> None:
    check_query_policy(REGISTRY.load("query_policies", name))


def test_the_approaches_and_the_help_name_registered_built_ins() -> None:
    for explorer, policy in APPROACHES.values():
        assert REGISTRY.sources["explorers"][explorer] == "built-in"
        assert REGISTRY.sources["query_policies"][policy] == "built-in"


# -- what the checks catch ------------------------------------------------------------------


class Forgetful(Lookahead):
    """Lookahead whose start forgets to drop the plan of the last episode."""

    def start(self, state: State, models: Models, rng: np.random.Generator) -> None:
        self.models = models


class Wild(Lookahead):
    """Lookahead whose actions' parameters may leave the controller's bounds."""

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None:
        action = super().next_action(state, rng)
        assert action is not None
        return Action(action.controller, action.objects, tuple(p + 5.0 for p in action.params))


class Unseeded(Lookahead):
    """Lookahead that draws its trajectories from a generator of its own."""

    def next_action(self, state: State, rng: np.random.Generator) -> Action | None:
        return super().next_action(state, np.random.default_rng())


def explorer(cls: type[Lookahead]) -> Callable[..., Lookahead]:
    def make(*, context: ExplorerContext) -> Lookahead:
        return cls(context.controllers, context.simulate, context.config.max_trajs)

    make.__name__ = cls.__name__
    return make


@pytest.mark.parametrize(
    ("make", "sub_check"),
    [
        (explorer(Forgetful), "restart"),
        (explorer(Wild), "actions"),
        (explorer(Unseeded), "deterministic"),
        (lambda *, context: object(), "builds"),
        (lambda ctx: lookahead(context=ctx), "builds"),  # takes no context= keyword
    ],
)
def test_check_explorer_names_the_broken_promise(make: Any, sub_check: str) -> None:
    with pytest.raises(AssertionError, match=rf"^check_explorer\[{sub_check}\]"):
        check_explorer(make)


Policy = Callable[[State, Sequence[GroundAtom], LearnedInterpretation, np.random.Generator], Any]


def policy(fn: Policy) -> Callable[..., Policy]:
    def make(*, context: QueryContext) -> Policy:
        return fn

    return make


class Counting:
    """Asks about the first atom every other call: it remembers its calls."""

    def __init__(self) -> None:
        self.calls = 0

    def __call__(self, state: State, atoms: Sequence[GroundAtom], *_: Any) -> list[GroundAtom]:
        self.calls += 1
        return list(atoms[:1]) if self.calls % 2 else []


@pytest.mark.parametrize(
    ("make", "sub_check"),
    [
        (policy(lambda s, atoms, i, rng: tuple(atoms)), "subset"),
        (policy(lambda s, atoms, i, rng: list(atoms[:1]) * 2), "subset"),
        # pops from the list it was offered, on purpose (mypy sees only a Sequence)
        (policy(lambda s, atoms, i, rng: [atoms.pop()] if atoms else []), "subset"),  # type: ignore[attr-defined]
        (policy(lambda s, atoms, i, rng: [atoms[0]] if atoms else None), "empty"),
        (lambda *, context: Counting(), "stateless"),
        (policy(lambda s, atoms, i, rng: list(atoms) if np.random.rand() < 0.5 else []),
         "stateless"),
        (lambda *, context: "not callable", "builds"),
    ],
)  # fmt: skip
def test_check_query_policy_names_the_broken_promise(make: Any, sub_check: str) -> None:
    with pytest.raises(AssertionError, match=rf"^check_query_policy\[{sub_check}\]"):
        check_query_policy(make)


# -- drop-ins written from docs/plugins.md --------------------------------------------------


def documented(group: str, name: str) -> str:
    """The complete example in docs/plugins.md that registers ``name`` in ``group``."""
    text = (ROOT / "docs" / "plugins.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    (block,) = [b for b in blocks if f'@apl.registry.plugin("{group}", "{name}")' in b]
    return str(block)


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    plugins = tmp_path / "my_plugins"
    plugins.mkdir()
    (plugins / "greedy.py").write_text(documented("explorers", "greedy"))
    (plugins / "most_uncertain.py").write_text(documented("query_policies", "most-uncertain"))
    return plugins


def test_documented_drop_ins_pass_the_checks_and_drive_a_run(folder: Path, tmp_path: Path) -> None:
    listing = apl_here("plugins", "--plugins", folder)
    assert listing.returncode == 0, listing.stderr
    assert re.search(r"greedy\s+file .*greedy\.py", listing.stdout)
    assert re.search(r"most-uncertain\s+file .*most_uncertain\.py", listing.stdout)

    registry = Registry.discover([folder], use_env=False)
    check_explorer(registry.load("explorers", "greedy"))
    check_query_policy(registry.load("query_policies", "most-uncertain"))

    run = tmp_path / "run"
    result = apl_here(
        "learn", "--plugins", folder, "--explorer", "greedy", "--query-policy", "most-uncertain",
        "--config", fast_toml(tmp_path), "--transitions", "6", "--tasks", "2", "--out", run,
        "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    config = json.loads((run / "config.json").read_text())
    assert (config["explorer"], config["query_policy"]) == ("greedy", "most-uncertain")
    assert json.loads((run / "plugins.json").read_text()) == {"folders": [str(folder.resolve())]}
    rows = metrics(run)
    assert rows[-1]["transitions"] == 6
    # at most one atom a state: PickPlace1D episodes are 3 actions, 4 states
    assert 0 < rows[-1]["query_cost"] <= 4 * rows[-1]["episode"]
    resumed = apl_here("learn", "--resume", run, "--trust-run", "--json")  # its own folder
    assert resumed.returncode == 0, resumed.stderr
    assert metrics(run) == rows


def test_an_unknown_or_malformed_explorer_is_refused_in_one_line(
    folder: Path, tmp_path: Path
) -> None:
    error = one_line_error(apl_here("learn", "--explorer", "greedy", "--out", tmp_path / "a"))
    assert "unknown explorer 'greedy'; choose one of glib, hybrid, lookahead, none, random" in error
    (folder / "hollow.py").write_text(
        "import apl.registry\n\n\n@apl.registry.plugin('query_policies', 'hollow')\n"
        "def hollow(*, context):\n    return 42\n"
    )
    error = one_line_error(
        apl_here("learn", "--plugins", folder, "--query-policy", "hollow", "--out", tmp_path / "b")
    )
    assert "query policy plugin 'hollow' built a int, which has no __call__()" in error
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
