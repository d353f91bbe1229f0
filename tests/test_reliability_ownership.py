"""apl writes only files it owns.

Every output folder (``--out`` of ``apl learn``, ``apl plan`` and ``apl report``, and
``--results`` of ``apl results add`` and ``apl sweep``) is refused in one line when it holds
files apl did not write there, unless it is apl's own kind of folder (:mod:`apl.owned`); a
symbolic link inside a run folder is refused rather than written through; two
``apl results add`` of one cell at once end with one cell and one refusal; and a refused
command changes no file. Each refusal is checked to leave every file there, hidden ones and
those in subfolders included, byte for byte as it was.
"""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path
from typing import Any

import pytest
from reliability_support import FAST_ARGS, apl_here, fast_config, fast_toml, one_line_error

import apl.results
from apl.loop import Run, build
from apl.owned import MARKER, marked_kind
from apl.registry import Registry
from apl.runlock import own


def state(folder: Path) -> dict[str, Any]:
    """Every entry under ``folder`` (links not followed): a file's bytes, a link's target,
    a folder as itself; the same after a refusal as before it."""
    found: dict[str, Any] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            key = str(path.relative_to(folder))
            if path.is_symlink():
                found[key] = ("link", os.readlink(path))
            elif path.is_dir():
                found[key] = "folder"
            else:
                found[key] = path.read_bytes()
    return found


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A whole fast run made by ``apl learn``: marked, with its lock and its log."""
    root = tmp_path_factory.mktemp("finished")
    result = apl_here("learn", *FAST_ARGS, "--config", fast_toml(root), "--out", root / "run")
    assert result.returncode == 0, result.stderr
    return root / "run"


@pytest.fixture(scope="module")
def started(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A fast run stopped after its first checkpoint (before any episode), made in-process
    as an earlier build's run: no marker."""
    run_dir = tmp_path_factory.mktemp("started") / "run"
    config = fast_config()
    Run(config, run_dir, build(config, Registry.discover(use_env=False), run_dir)).start()
    return run_dir


def copy(run: Path, to: Path) -> Path:
    shutil.copytree(run, to, symlinks=True)
    return to


# -- apl learn --out ----------------------------------------------------------------------


def test_learn_refuses_a_folder_holding_a_users_config(tmp_path: Path) -> None:
    """The issue's case: P holds a config.json of the user's (no checkpoint), their
    metrics.jsonl and a temporary-looking file in a subfolder: refused in one line, and
    nothing there is overwritten or deleted."""
    folder = tmp_path / "P"
    (folder / "sub").mkdir(parents=True)
    (folder / "config.json").write_text('{"domain": "pickplace1d", "seed": 7}\n')
    (folder / "metrics.jsonl").write_text('{"mine": 1}\n')
    (folder / "sub" / ".data.abcdefgh.tmp").write_text("my data")
    before = state(folder)
    line = one_line_error(
        apl_here("learn", *FAST_ARGS, "--config", fast_toml(tmp_path), "--out", folder)
    )
    assert f"{folder} holds files that are not an apl run folder (config.json," in line
    assert line.endswith("give a new or empty folder as --out")
    assert state(folder) == before


def test_learn_refuses_a_folder_apl_made_for_something_else(tmp_path: Path) -> None:
    """A plan folder apl wrote is apl's, but not a run folder: ``apl learn --out`` into it
    is refused, naming its kind."""
    plans = tmp_path / "plans"
    done = apl_here("plan", "--oracle", "--tasks", "1", "--out", plans, "--json")
    assert done.returncode == 0, done.stderr
    assert marked_kind(plans) == "plan"
    before = state(plans)
    line = one_line_error(
        apl_here("learn", *FAST_ARGS, "--config", fast_toml(tmp_path), "--out", plans)
    )
    assert f"{plans} is an apl plan folder, not an apl run folder; give another --out" in line
    assert state(plans) == before


def test_a_new_run_folder_is_marked_before_anything_else(finished: Path) -> None:
    """The marker is what makes a run folder apl's own; ``apl learn`` wrote it."""
    assert marked_kind(finished) == "run"
    assert (finished / MARKER).read_text() == '{"apl": "run"}\n'


def test_temporaries_are_removed_only_where_the_run_writes(started: Path, tmp_path: Path) -> None:
    """A resumed run deletes the temporaries of its own atomic writes (in the run folder,
    learned/ and snapshots/), and not a temporary-looking file in a subfolder of the
    user's: only the folders the run writes are searched, not the whole tree."""
    run = copy(started, tmp_path / "run")
    ours = [run / ".checkpoint.json.abcd1234.tmp", run / "learned" / ".domain.pddl.k2j4h6g8.tmp"]
    for path in ours:
        path.write_text("part of a killed write")
    (run / "notes").mkdir()
    theirs = run / "notes" / ".draft.abcdefgh.tmp"
    theirs.write_text("the user's")
    done = apl_here("learn", "--resume", run, "--json")
    assert done.returncode == 0, done.stderr
    assert not any(p.exists() for p in ours)
    assert theirs.read_text() == "the user's"


# -- links inside a run folder ------------------------------------------------------------


@pytest.mark.parametrize("entry", [".apl.lock", "log.txt", "learned"])
def test_a_link_in_a_run_folder_is_refused_not_followed(
    started: Path, tmp_path: Path, entry: str
) -> None:
    """The run's lock, its log or its learned/ folder replaced by a link to a file or folder
    of the user's (whose target a resume would truncate to a pid, append log lines to, or
    whose domain.pddl it would replace): ``apl learn --resume`` is refused in one line, and
    the target and every file of the run are as they were."""
    run = copy(started, tmp_path / "run")
    victim = tmp_path / "mine"
    if entry == "learned":
        shutil.copytree(run / "learned", victim)
        shutil.rmtree(run / "learned")
    else:
        victim.write_text("the user's own file\n")
        (run / entry).unlink(missing_ok=True)
    (run / entry).symlink_to(victim)
    before, victim_before = state(run), state(tmp_path)
    line = one_line_error(apl_here("learn", "--resume", run))
    assert str(run / entry) in line and "symbolic link" in line
    assert state(run) == before and state(tmp_path) == victim_before


def test_a_run_started_again_refuses_a_link_to_its_log(tmp_path: Path) -> None:
    """A run folder killed before its first checkpoint (marker, config.json, build.json)
    with log.txt a link: starting the run again (not a resume, which reads the run's files
    first) is refused by the owner's check, before the log is opened."""
    run = tmp_path / "run"
    run.mkdir()
    toml = fast_toml(tmp_path)
    (run / MARKER).write_text('{"apl": "run"}\n')
    (run / "config.json").write_text("{}\n")
    (run / "build.json").write_text("{}\n")
    victim = tmp_path / "mine.txt"
    victim.write_text("the user's own file\n")
    (run / "log.txt").symlink_to(victim)
    before = state(tmp_path)
    line = one_line_error(apl_here("learn", *FAST_ARGS, "--config", toml, "--out", run))
    assert f"{run / 'log.txt'} is a symbolic link" in line
    assert state(tmp_path) == before


# -- a refused command changes no file (item 10) -------------------------------------------


def test_a_refused_resume_changes_no_file(finished: Path, tmp_path: Path) -> None:
    """A resume refused after the run folder was taken (metrics.jsonl lacks a line the
    checkpoint counts) changes no file: the lock holds what it held before (not the
    refused process's pid), and log.txt has no new line."""
    run = copy(finished, tmp_path / "run")
    (run / ".apl.lock").write_text("4242\n")  # the pid of the process that made the run
    lines = (run / "metrics.jsonl").read_text().splitlines(keepends=True)
    (run / "metrics.jsonl").write_text("".join(lines[:-1]))
    before = state(run)
    line = one_line_error(apl_here("learn", "--resume", run))
    assert "metrics.jsonl" in line
    assert state(run) == before


def test_the_lock_holds_the_owners_pid_only_while_it_owns(tmp_path: Path) -> None:
    """While owned, .apl.lock names the owner (for another process's refusal); on release
    it holds again what it held."""
    run = tmp_path / "run"
    run.mkdir()
    (run / MARKER).write_text('{"apl": "run"}\n')
    (run / ".apl.lock").write_text("4242\n")
    with own(run):
        assert (run / ".apl.lock").read_text() == f"{os.getpid()}\n"
    assert (run / ".apl.lock").read_text() == "4242\n"


def test_a_second_sweep_on_a_running_cell_is_one_line(tmp_path: Path) -> None:
    """A sweep whose cell another process owns now (a first sweep running it) is refused
    before it starts anything, in one line naming the holder, exit 2 (not a failed cell's
    RunLockError record and exit 1)."""
    out = tmp_path / "sweep"
    cell = out / "pickplace1d" / "main" / "seed0"
    toml = fast_toml(tmp_path)
    with own(cell):
        before = state(tmp_path)
        result = apl_here(
            "sweep", "--domains", "pickplace1d", "--approaches", "main", "--seeds", "0",
            "--transitions", "3", "--tasks", "1", "--config", toml, "--out", out, "--workers", "1",
        )  # fmt: skip
        line = one_line_error(result)
        assert f"{cell} is in use by apl process {os.getpid()}" in line
        assert state(tmp_path) == before


def test_a_sweep_refuses_a_results_folder_of_the_users(tmp_path: Path) -> None:
    """``apl sweep --results R`` with R a folder of the user's: refused before any run."""
    mine = tmp_path / "R"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine\n")
    toml = fast_toml(tmp_path)
    before = state(tmp_path)
    result = apl_here(
        "sweep", "--domains", "pickplace1d", "--approaches", "main", "--seeds", "0",
        "--transitions", "3", "--tasks", "1", "--config", toml,
        "--out", tmp_path / "sweep", "--results", mine, "--workers", "1",
    )  # fmt: skip
    line = one_line_error(result)
    assert f"{mine} holds files that are not an apl results folder (notes.txt)" in line
    assert line.endswith("give a new or empty folder as --results")
    assert state(tmp_path) == before


# -- apl report --out and apl plan --out --------------------------------------------------


def test_report_refuses_a_folder_of_the_users(finished: Path, tmp_path: Path) -> None:
    """A folder holding the user's summary.md, runs.csv and explorers.png: the report used
    to overwrite the first two and delete the third."""
    folder = tmp_path / "D"
    (folder / "sub").mkdir(parents=True)
    (folder / "summary.md").write_text("# My thesis notes\n")
    (folder / "runs.csv").write_text("mine\n")
    (folder / "explorers.png").write_bytes(b"\x89PNG mine")
    (folder / "sub" / "figure.png").write_bytes(b"mine")
    before = state(folder)
    line = one_line_error(apl_here("report", finished, "--out", folder))
    assert f"{folder} holds files that are not an apl report folder (explorers.png," in line
    assert state(folder) == before


def test_report_rewrites_its_own_folder_and_only_its_files(finished: Path, tmp_path: Path) -> None:
    """A report folder apl made is rewritten; so is one an earlier build made (known by its
    summary.md's first line), keeping a README.md beside it, as docs/results holds one."""
    mine = tmp_path / "report"
    for _ in range(2):
        done = apl_here("report", finished, "--out", mine)
        assert done.returncode == 0, done.stderr
    assert marked_kind(mine) == "report"
    old = tmp_path / "old"
    old.mkdir()
    (old / "summary.md").write_text("# Report on 1 run\n")
    (old / "README.md").write_text("what these figures are\n")
    done = apl_here("report", finished, "--out", old)
    assert done.returncode == 0, done.stderr
    assert (old / "README.md").read_text() == "what these figures are\n"
    assert (old / "summary.md").read_text().startswith("# Report on 1 run")


def test_a_link_in_a_report_folder_is_refused(finished: Path, tmp_path: Path) -> None:
    """apl's own report folder whose summary.md is a link to a file of the user's: the
    report is refused rather than written through the link, and the file is as it was."""
    folder = tmp_path / "report"
    assert apl_here("report", finished, "--out", folder).returncode == 0
    victim = tmp_path / "thesis.md"
    victim.write_text("my thesis\n")
    (folder / "summary.md").unlink()
    (folder / "summary.md").symlink_to(victim)
    before = state(tmp_path)
    line = one_line_error(apl_here("report", finished, "--out", folder))
    assert f"{folder / 'summary.md'} is a symbolic link" in line
    assert state(tmp_path) == before


def test_plan_refuses_a_folder_of_the_users(tmp_path: Path) -> None:
    """A folder holding the user's domain.pddl, results.json and a plan: ``apl plan
    --out`` is refused before planning, nothing changed; a folder apl's plan wrote is
    rewritten."""
    folder = tmp_path / "D"
    (folder / "plans").mkdir(parents=True)
    (folder / "domain.pddl").write_text("(define (domain mine))\n")
    (folder / "results.json").write_text('{"mine": true}\n')
    (folder / "plans" / "task000.plan").write_text("(my-step)\n")
    before = state(folder)
    line = one_line_error(apl_here("plan", "--oracle", "--tasks", "1", "--out", folder))
    assert f"{folder} holds files that are not an apl plan folder (domain.pddl, plans," in line
    assert state(folder) == before
    ours = tmp_path / "ours"
    for _ in range(2):
        done = apl_here("plan", "--oracle", "--tasks", "1", "--out", ours, "--json")
        assert done.returncode == 0, done.stderr
    assert (ours / "plans" / "task000.plan").is_file()


# -- apl results add --results -------------------------------------------------------------


def test_results_add_refuses_a_folder_of_the_users(finished: Path, tmp_path: Path) -> None:
    mine = tmp_path / "R"
    (mine / "pickplace1d").mkdir(parents=True)
    (mine / "notes.txt").write_text("mine\n")
    before = state(mine)
    line = one_line_error(apl_here("results", "add", finished, "--results", mine))
    assert f"{mine} holds files that are not an apl results folder (notes.txt, pickplace1d)" in line
    assert state(mine) == before


def test_results_add_into_a_new_folder_marks_it(finished: Path, tmp_path: Path) -> None:
    """A new results folder is apl's from its first cell; an earlier build's (cells, a
    README, no marker: the repository's results/) takes more cells without a marker."""
    new = tmp_path / "new"
    assert apl_here("results", "add", finished, "--results", new).returncode == 0
    assert marked_kind(new) == "results"
    old = tmp_path / "old"
    shutil.copytree(new, old)
    (old / MARKER).unlink()
    (old / "README.md").write_text("the study\n")
    run = copy(finished, tmp_path / "run")
    done = apl_here("results", "add", run, "--results", old, "--replace")
    assert done.returncode == 0, done.stderr
    assert not (old / MARKER).exists() and (old / "README.md").read_text() == "the study\n"


def test_replace_refuses_a_cell_holding_files_of_the_users(finished: Path, tmp_path: Path) -> None:
    """``--replace`` deletes a cell; one that holds a file a cell does not (the user's
    notes) is refused, not deleted."""
    results = tmp_path / "results"
    assert apl_here("results", "add", finished, "--results", results).returncode == 0
    cell = results / "pickplace1d" / "main" / "seed0"
    (cell / "notes.md").write_text("why this seed matters\n")
    before = state(results)
    line = one_line_error(apl_here("results", "add", finished, "--results", results, "--replace"))
    assert f"{cell} holds files that a results cell does not (notes.md)" in line
    assert state(results) == before


def test_two_adds_of_one_cell_at_once_one_is_refused(
    finished: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Two ``apl results add`` of runs of one cell at once: exactly one succeeds, and the
    other does not silently replace its cell. Here the ``apl`` command is held inside its
    write, after its check that the cell is not there, while a second add puts the cell
    there; the command is then refused in one line and the cell is the second's, whole."""
    results = tmp_path / "results"
    first_run, second_run = copy(finished, tmp_path / "a"), copy(finished, tmp_path / "b")
    real_summary = apl.results.summary
    second: list[Path | BaseException] = []

    def add_second() -> None:
        try:
            second.append(apl.results.add(second_run, results))
        except BaseException as err:
            second.append(err)

    def held_summary(run_dir: Path, *args: Any, **kwargs: Any) -> dict[str, Any]:
        if run_dir == first_run:  # the command's add: let the other run meanwhile
            thread = threading.Thread(target=add_second)
            thread.start()
            thread.join(timeout=120)
        return real_summary(run_dir, *args, **kwargs)

    monkeypatch.setattr(apl.results, "summary", held_summary)
    cell = results / "pickplace1d" / "main" / "seed0"
    line = one_line_error(apl_here("results", "add", first_run, "--results", results))
    assert f"{cell} already holds this cell; pass --replace to overwrite it" in line
    assert second == [cell]
    summary = (cell / "summary.json").read_text()
    assert '"seed": 0' in summary
    assert sorted(p.name for p in cell.parent.iterdir()) == ["seed0"]  # no staging left
