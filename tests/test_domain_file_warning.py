"""``apl plan --run RUN --domain-file EDITED.pddl`` warns, one stderr line per operator,
about each operator of the edited file that no learned operator is named like (renamed or
new): it has no learned sampler and samples uniformly within its controller's bounds."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from reliability_support import apl, learn_in_process

WARNING = re.compile(
    r"(?P<file>\S+): operator (?P<name>\w+) has no learned sampler \(no learned operator is "
    r"named (?P=name); the learned ones are (?P<learned>[\w, ]+)\), so it samples uniformly "
    r"within PickPlace's bounds; keep a learned operator's name to keep its sampler"
)

#: an operator no learned one is named like
EXTRA = """
  ; controller: PickPlace()
  (:action Extra
    :parameters (?robot0 - robot)
    :precondition (and (HandEmpty ?robot0))
    :effect (and (not (HandEmpty ?robot0)))
  )
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("warning") / "run"
    learn_in_process(path)
    return path


def _warnings(run_dir: Path, edited: Path) -> list[re.Match[str]]:
    """The warning lines ``apl plan`` writes to stderr, in a process of its own (as a
    person's shell runs it: no logging set up but apl's)."""
    result = apl("plan", "--run", run_dir, "--domain-file", edited, "--tasks", "1", "--json")
    assert result.returncode == 0, result.stderr
    return [m for line in result.stderr.splitlines() if (m := WARNING.fullmatch(line))]


def test_a_renamed_and_an_added_operator_are_each_warned_of_in_one_line(
    run_dir: Path, tmp_path: Path
) -> None:
    learned = (run_dir / "learned" / "domain.pddl").read_text()
    names = [line.split()[1] for line in learned.splitlines() if "(:action" in line]
    assert "PickPlace0" in names and "MyPlace" not in names and "Extra" not in names
    # PickPlace0 renamed MyPlace, and an operator Extra added before the domain's ")"
    text = learned.replace("(:action PickPlace0\n", "(:action MyPlace\n", 1)
    text = text.rstrip().removesuffix(")") + EXTRA + ")\n"
    edited = tmp_path / "edited.pddl"
    edited.write_text(text)
    warned = _warnings(run_dir, edited)
    assert all(m["file"] == str(edited) for m in warned)
    assert all(m["learned"] == ", ".join(sorted(names)) for m in warned)
    assert [m["name"] for m in warned] == ["MyPlace", "Extra"]


def test_an_edit_that_keeps_every_name_is_not_warned_of(run_dir: Path, tmp_path: Path) -> None:
    edited = tmp_path / "same-names.pddl"
    edited.write_text((run_dir / "learned" / "domain.pddl").read_text())
    assert _warnings(run_dir, edited) == []
