"""docs/plugins.md is a reference an explorer or query policy can be written from: the
``interpretation`` calls it documents exist and answer in the shapes and units it says,
its helpers import from where it says, ``Controller.param_dim`` is the property it says,
every config key a built-in reads is listed with its default, the checkers' small config
is given as it is, and *Which files are read* says what a plugin folder's loading does."""

from __future__ import annotations

import inspect
import math
import re
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from apl.abstraction import all_ground_atoms
from apl.config import LearnConfig
from apl.explore import explorers, query
from apl.loop import explorer_context
from apl.registry import Registry
from apl.structs import Controller
from apl.testing import exploration

ROOT = Path(__file__).parents[1]
DOCS = (ROOT / "docs" / "plugins.md").read_text()
#: the part of the page about explorers and query policies
EXPLORATION = DOCS[DOCS.index("# Writing an explorer or a query policy") :]


def _rows(text: str) -> dict[str, str]:
    """Markdown table rows by their first cell's code: ``| `max_trajs` | ...`` -> row."""
    return {m.group(1): m.group(0) for m in re.finditer(r"^\| `([^`]+)` \|.*$", text, re.M)}


def test_the_documented_interpretation_calls_answer_in_their_shapes_and_units() -> None:
    world = exploration._world()
    interpretation = world.models.interpretation
    state = world.tasks[0].init
    atoms = all_ground_atoms(world.models.predicates, state.objects)
    predicate = atoms[0].predicate
    groundings = [a.objects for a in atoms if a.predicate == predicate]
    calls = {
        "interpretation.proba(state, atoms)": (interpretation.proba(state, atoms), (len(atoms),)),
        "interpretation.entropy(state, atoms)": (
            interpretation.entropy(state, atoms),
            (len(atoms),),
        ),
        "interpretation[P](state, groundings)": (
            interpretation[predicate](state, groundings),
            (len(groundings),),
        ),
        "interpretation[P].member_proba(state, groundings)": (
            interpretation[predicate].member_proba(state, groundings),
            (3, len(groundings)),  # the checkers' fixture ensembles have 3 members
        ),
    }
    rows = _rows(EXPLORATION)
    for call, (answer, shape) in calls.items():
        assert call in rows, call
        assert np.shape(answer) == shape, call
    assert "shape `(k, n)`" in rows["interpretation[P].member_proba(state, groundings)"]
    entropy = interpretation.entropy(state, atoms)
    assert entropy.min() >= 0 and entropy.max() <= math.log(2)
    assert "in nats" in rows["interpretation.entropy(state, atoms)"]
    assert interpretation.proba(state, []).shape == (0,)  # "offered none, an empty array"


def test_the_documented_helpers_import_and_param_dim_is_a_property() -> None:
    (block,) = [
        b
        for b in re.findall(r"```python\n(.*?)```", EXPLORATION, re.S)
        if b.startswith("from apl.abstraction import abstract, all_ground_atoms")
    ]
    names: dict[str, object] = {}
    exec(block, names)
    for name in ("random_action", "all_ground_atoms", "abstract", "binary_entropy"):
        assert callable(names[name]), name
    assert isinstance(inspect.getattr_static(Controller, "param_dim"), property)
    assert "`param_dim`, the number of parameters, which is a **property**" in EXPLORATION


def _keys_read() -> set[str]:
    """The config keys the built-in explorers and query policies read: from their modules,
    from the context's planner (``explorer_context``) and, for Ask Randomly's
    ``config.query_p``, the key that property reads."""
    source = "".join(inspect.getsource(part) for part in (explorers, query, explorer_context))
    read = set(re.findall(r"config\.(\w+)", source))
    if "query_p" in read:
        query_p = inspect.getsource(inspect.getattr_static(LearnConfig, "query_p").fget)
        read |= set(re.findall(r"self\.(\w+)", query_p)) - {"domain"}
    return read & {f.name for f in fields(LearnConfig)}


def _toml(value: object) -> str:
    """A default as the page writes it: TOML's spelling, ``unset`` for None."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    return f'`"{value}"`' if isinstance(value, str) else f"`{value}`"


def test_every_config_key_a_built_in_reads_is_listed_with_its_default() -> None:
    keys = _keys_read()
    assert {"max_trajs", "alpha", "glib_timeout", "random_query_p"} <= keys
    rows = _rows(EXPLORATION)
    defaults = LearnConfig().to_json()
    for key in sorted(keys):
        assert key in rows, f"{key} is not in docs/plugins.md's table of the built-ins' keys"
        assert f"| `{key}` | {_toml(defaults[key])} |" in rows[key], rows[key]


def test_the_checkers_small_config_is_given_as_it_is() -> None:
    default = LearnConfig()
    small = {
        f.name: getattr(exploration.CONFIG, f.name)
        for f in fields(LearnConfig)
        if getattr(exploration.CONFIG, f.name) != getattr(default, f.name)
    }
    assert small
    for key, value in small.items():
        assert f"`{key} = {value}`" in EXPLORATION, key


def test_which_files_of_a_plugin_folder_are_read(tmp_path: Path) -> None:
    mark = (
        "import apl.registry\n\n\n@apl.registry.plugin('query_policies', {!r})\n"
        "def p(*, context):\n    return None\n"
    )
    for name, path in (("private", "_private.py"), ("hidden", ".hidden.py"),
                       ("init", "__init__.py"), ("nested", "sub/nested.py"),
                       ("upper", "upper.PY")):  # fmt: skip
        (tmp_path / path).parent.mkdir(exist_ok=True)
        (tmp_path / path).write_text(mark.format(name))
    read = set(Registry.discover([tmp_path], use_env=False).names("query_policies"))
    assert {"private", "hidden", "init"} <= read and not {"nested", "upper"} & read
    assert "(not\nsubfolders, and files whose names start with `_` too)" not in DOCS
    assert "(`_private.py`, `__init__.py` and `.hidden.py` are read too)" in DOCS
    assert "files in\nsubfolders are not read" in DOCS


@pytest.mark.parametrize(
    ("name", "factory"),
    [("lookahead", explorers.lookahead), ("glib", explorers.glib), ("hybrid", explorers.hybrid),
     ("entropy", query.entropy), ("bald", query.bald), ("random", query.ask_randomly)],
)  # fmt: skip
def test_each_built_in_option_is_listed(name: str, factory: Callable[..., object]) -> None:
    options = [p for p in inspect.signature(factory).parameters if p != "context"]
    table = EXPLORATION[EXPLORATION.index("| plugin | options |") :].split("\n\n")[0]
    lines = [line for line in table.splitlines() if f"`{name}`" in line]
    assert options and lines
    for option in options:
        assert any(f"`{option}`" in line for line in lines), (name, option)
