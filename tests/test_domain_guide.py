"""docs/writing-a-domain.md cannot rot: its worked example is built from the page's own
code blocks, registered as the page says, and put through what the page promises of it:
``check_domain``, ``apl plugins``, ``apl plan --oracle`` with the output the page shows,
and a short ``apl learn`` with the page's options, then ``plan`` and ``pddl`` on its run.

The commands run through the console script's ``main()`` in this process, in a folder
holding ``my_plugins/lights.py`` as the page names it; the learning run is the fast one
of the reliability tests (a few seconds), on the page's command line with fewer
transitions and tasks.
"""

from __future__ import annotations

import inspect
import json
from pathlib import Path

import pytest
from domain_guide import FILE, FOLDER, code_blocks, commands, section, write_plugin
from reliability_support import apl_here, fast_toml

from apl.domain import Domain
from apl.domains.pybullet_world.domain import PyBulletDomain
from apl.structs import Controller


@pytest.fixture()
def guide_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder holding the page's plugin file, made the current folder."""
    write_plugin(tmp_path)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _command(text: str, *prefix: str) -> list[str]:
    """The page's one ``$ apl`` command of ``text`` that starts with ``prefix``."""
    found = [args for args in commands(text) if tuple(args[: len(prefix)]) == prefix]
    assert len(found) == 1, (prefix, commands(text))
    return found[0]


def _with(args: list[str], **values: str) -> list[str]:
    """``args`` with the value after each ``--OPTION`` named in ``values`` replaced."""
    out = list(args)
    for option, value in values.items():
        out[out.index(f"--{option}") + 1] = value
    return out


def test_the_contract_names_every_member_the_base_classes_require() -> None:
    contract = section("The contract")
    for member in [*sorted(Domain.__abstractmethods__), "name", "horizon"]:
        assert f"| `{member}" in contract, member
    for split in ("demo", "explore", "test"):
        assert f'`"{split}"`' in contract
    for piece in ("Type", "Predicate", "Controller", "Operator", "Variable", "Task", "State"):
        assert f"| `{piece}(" in contract, piece
    assert isinstance(inspect.getattr_static(Controller, "param_dim"), property)
    assert "`param_dim` is a **property**" in contract
    pybullet = section("The PyBullet route")
    for hook in sorted(PyBulletDomain.__abstractmethods__ - Domain.__abstractmethods__):
        assert f"| `{hook}(" in pybullet, hook
    signature = inspect.signature(PyBulletDomain.demonstration)
    assert "tuple[list[Action], bool]" in str(signature.return_annotation)


def test_the_worked_example_passes_check_domain_as_the_page_runs_it(guide_folder: Path) -> None:
    (snippet,) = code_blocks(section("Check it"), "python")
    namespace: dict[str, object] = {}
    exec(compile(snippet, "writing-a-domain.md", "exec"), namespace)  # raises on a failure
    domain = namespace["domain"]
    assert isinstance(domain, Domain) and domain.name == "lights"
    assert type(domain).__module__ == "apl_dropin_lights"  # the page's file, as a drop-in


def test_apl_plugins_lists_it_and_the_oracle_solves_as_the_page_shows(guide_folder: Path) -> None:
    check = section("Check it")
    listed = apl_here(*_command(check, "plugins"))
    assert listed.returncode == 0, listed.stderr
    assert f"  lights          file {FOLDER}/{FILE}" in listed.stdout.splitlines()
    planned = apl_here(*_command(check, "plan", "--oracle"))
    assert planned.returncode == 0, planned.stderr
    (shown,) = [b for b in code_blocks(check, "console") if "$ apl plan --oracle" in b]
    for line in shown.splitlines()[1:]:
        if line.startswith("$ "):
            break
        if not line.startswith("median task seconds"):  # the one line that is a time
            assert line in planned.stdout.splitlines(), (line, planned.stdout)
    pddl = apl_here(*_command(check, "pddl", "--oracle"))
    assert pddl.returncode == 0, pddl.stderr
    for operator in ("MoveTo", "ToggleOn", "ToggleOff"):
        assert f"(:action {operator}" in pddl.stdout


def test_a_short_learn_on_the_worked_example_with_the_pages_options(guide_folder: Path) -> None:
    learn = section("Learn on it")
    (options,) = code_blocks(learn, "toml")
    config = fast_toml(guide_folder, options)
    args = _with(_command(learn, "learn"), transitions="12", tasks="3")
    result = apl_here(*args, "--config", config, "--json")
    assert result.returncode == 0, result.stderr[-2000:]
    summary = json.loads(result.stdout)
    assert summary["transitions"] == 12
    run = guide_folder / "runs" / "lights-main-s0"
    assert json.loads((run / "config.json").read_text())["domain_options"] == {"lamps": 2}
    planned = apl_here(*_with(_command(learn, "plan", "--run"), tasks="3"), "--json")
    assert planned.returncode == 0, planned.stderr[-2000:]
    assert json.loads(planned.stdout)["tasks"] == 3
    pddl = apl_here(*_command(learn, "pddl", "--run"))
    assert pddl.returncode == 0, pddl.stderr
    assert "; controller: Move(" in pddl.stdout and "; controller: Toggle(" in pddl.stdout
