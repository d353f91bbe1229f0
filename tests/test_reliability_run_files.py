"""A damaged run folder gets a one-line error naming the file and the field, and loses nothing.

Each case edits one field of a finished run's checkpoint.json or config.json as a disk
fault, a bad merge or a hand edit might, then runs ``apl learn --resume`` and ``apl plan
--run``: each must refuse with exit code 2 and one ``apl: error:`` line, and the run's
metrics.jsonl must be byte-for-byte as it was (a trusted negative ``metrics_lines`` used to
delete lines at every resume).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from reliability_support import Result, apl_here, learn_in_process, one_line_error
from run_file_damage import (
    ANSWERS,
    CHECKPOINT,
    COMMANDS,
    DAMAGES,
    DOMAIN,
    HUMAN_DAMAGES,
    PLUGINS,
    as_human_run,
    check_command,
    copy_run,
    reads,
    run_command,
)

from apl.checkpoint import config_digest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("shared") / "run"
    learn_in_process(path)
    return path


def _read_back(run: Path, command: str) -> Result:
    """``apl learn --resume RUN`` or ``apl plan --run RUN``: the two commands that read a run."""
    args = (
        ["plan", "--run", run, "--tasks", "1"] if command == "plan" else ["learn", "--resume", run]
    )
    return apl_here(*args)


def _set(*keys: str, value: Any) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        for key in keys[:-1]:
            data = data[key]
        data[keys[-1]] = value

    return edit


def _drop(*keys: str) -> Callable[[dict[str, Any]], None]:
    def edit(data: dict[str, Any]) -> None:
        for key in keys[:-1]:
            data = data[key]
        del data[keys[-1]]

    return edit


CHECKPOINT_CASES = {
    "negative metrics_lines": (
        _set("progress", "metrics_lines", value=-2),
        "progress.metrics_lines",
    ),
    "text metrics_lines": (_set("progress", "metrics_lines", value="x"), "progress.metrics_lines"),
    "negative transitions": (_set("progress", "transitions", value=-5), "progress.transitions"),
    "fractional episode": (_set("progress", "episode", value=1.5), "progress.episode"),
    "text generator": (_set("rngs", "explore", value="hello"), "rngs.explore"),
    "generator without a key": (_set("rngs", "loop", value={"state": 1}), "rngs.loop"),
    "missing generator": (_drop("rngs", "loop"), "rngs.loop is missing"),
    "list for rngs": (_set("rngs", value=[1, 2]), "'rngs' must be an object"),
    # a well-formed counter edited by hand: the checkpoint's own sha256 refuses it (a
    # metrics.jsonl cut short under an intact checkpoint: the test after this one)
    "more lines counted than written": (
        _set("progress", "metrics_lines", value=999),
        "does not match the sha256",
    ),
}


@pytest.mark.parametrize(
    ("case", "command"),
    [
        (case, command)
        for case in CHECKPOINT_CASES
        for command in ("resume", "plan")
        if not (command == "plan" and case == "more lines counted than written")  # no metrics
    ],
)
def test_a_damaged_checkpoint_is_one_line_naming_the_field(
    finished_run: Path, tmp_path: Path, case: str, command: str
) -> None:
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    edit, expected = CHECKPOINT_CASES[case]
    path = run / "checkpoint.json"
    data = json.loads(path.read_text())
    edit(data)
    path.write_text(json.dumps(data))
    before = (run / "metrics.jsonl").read_bytes()
    error = one_line_error(_read_back(run, command))
    assert str(path) in error or str(run / "metrics.jsonl") in error, error
    assert expected in error, error
    assert (run / "metrics.jsonl").read_bytes() == before


def test_metrics_cut_short_under_an_intact_checkpoint_is_refused(
    finished_run: Path, tmp_path: Path
) -> None:
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    metrics = run / "metrics.jsonl"
    metrics.write_text("".join(metrics.read_text().splitlines(keepends=True)[:1]))
    before = metrics.read_bytes()
    error = one_line_error(apl_here("learn", "--resume", run))
    assert str(metrics) in error and "were lost" in error, error
    assert metrics.read_bytes() == before


#: a damaged counted line of metrics.jsonl: (line number, what it becomes, what the error says)
METRICS_CASES: dict[str, tuple[int, bytes, str]] = {
    "garbled first line": (1, b'{"episode": 0, "solv', "1: not valid JSON"),
    "not UTF-8": (2, b'{"episode": 1, "solved": "\xff\xfe"}', "2: not UTF-8 text"),
    "a number": (1, b"7", "1: not a metrics line: not a JSON object"),
    "negative count": (2, b'{"episode": 1, "solved": -4}', "2: solved must be a whole number"),
}


@pytest.mark.parametrize("case", list(METRICS_CASES))
def test_a_damaged_counted_metrics_line_is_one_line_naming_file_and_line(
    finished_run: Path, tmp_path: Path, case: str
) -> None:
    """Any counted line, not only the last, and the file is left as it was."""
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    number, content, expected = METRICS_CASES[case]
    path = run / "metrics.jsonl"
    lines = path.read_bytes().splitlines(keepends=True)
    assert len(lines) > 2
    lines[number - 1] = content + b"\n"
    path.write_bytes(b"".join(lines))
    error = one_line_error(apl_here("learn", "--resume", run))
    assert f"{path}:{expected}" in error, error
    assert path.read_bytes() == b"".join(lines)


@pytest.mark.parametrize("content", ["null", "[1, 2]", "folder"])
@pytest.mark.parametrize("command", ["resume", "plan"])
def test_a_config_that_is_not_an_object_is_one_line(
    finished_run: Path, tmp_path: Path, content: str, command: str
) -> None:
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    config = run / "config.json"
    config.unlink()
    if content == "folder":
        config.mkdir()
    else:
        config.write_text(content)
    before = (run / "metrics.jsonl").read_bytes()
    error = one_line_error(_read_back(run, command))
    assert str(config) in error, error
    assert (run / "metrics.jsonl").read_bytes() == before


def test_ctrl_c_says_what_was_kept(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Ctrl-C in a run (typer turns it into exit code 130, not an exception) prints the
    one line that says the saved part is kept and how to resume, and exits 130."""
    from apl.loop import Run

    def interrupted(self: Run, *args: Any, **kwargs: Any) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(Run, "explore", interrupted)
    result = apl_here("learn", "--transitions", "3", "--tasks", "1", "--out", tmp_path / "run")
    assert result.returncode == 130
    assert result.stderr.strip().splitlines()[-1] == (
        "apl: interrupted; what was saved is kept (resume a run with --resume RUN)"
    )
    assert (tmp_path / "run" / "config.json").exists()


def _as_an_older_build_wrote_it(run: Path, key: str) -> None:
    """Make ``run`` a run folder of a build before ``key`` was added to the config: its
    config.json lacks the key, and its checkpoint's config digest covers that file."""
    config = json.loads((run / "config.json").read_text())
    del config[key]
    (run / "config.json").write_text(json.dumps(config, indent=2, sort_keys=True))
    path = run / "checkpoint.json"
    data = json.loads(path.read_text())
    del data["sha256"]
    data["config_sha256"] = config_digest(config)
    data["sha256"] = hashlib.sha256(json.dumps(data, separators=(",", ":")).encode()).hexdigest()
    path.write_text(json.dumps(data, separators=(",", ":")))


@pytest.mark.parametrize("command", ["resume", "plan"])
def test_a_run_an_older_build_made_is_read_with_the_new_keys_defaults(
    finished_run: Path, tmp_path: Path, command: str
) -> None:
    """Committed study cells and users' old run folders lack the keys added since (such as
    ``glib_max_samples``); they are read with those keys' defaults, not refused as a config
    changed by hand."""
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    _as_an_older_build_wrote_it(run, "glib_max_samples")
    before = (run / "metrics.jsonl").read_bytes()
    result = _read_back(run, command)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (run / "metrics.jsonl").read_bytes() == before


@pytest.mark.parametrize("command", ["resume", "plan"])
def test_a_config_changed_since_the_checkpoint_is_refused(
    finished_run: Path, tmp_path: Path, command: str
) -> None:
    run = Path(shutil.copytree(finished_run, tmp_path / "run"))
    config = run / "config.json"
    config.write_text(config.read_text().replace('"seed": 0', '"seed": 5'))
    before = (run / "metrics.jsonl").read_bytes()
    error = one_line_error(_read_back(run, command))
    assert f"{config}: not the config" in error, error
    assert (run / "metrics.jsonl").read_bytes() == before


# --- every kind of damage x every command that reads run files ------------------------------

#: (file, damage, command) that a command reads and finds harmless: plugins.json is read
#: only when a plugin the config names is not installed, so its content is never looked at
#: here; a checkpoint counting more metrics lines than there are, its checksum made to
#: match, is a valid checkpoint to the commands that do not read metrics.jsonl; and
HARMLESS = {
    *((PLUGINS, "nested 100,000 deep", command) for command in COMMANDS),
    (CHECKPOINT, "more lines counted than written", "plan --run"),
    (CHECKPOINT, "more lines counted than written", "pddl --run"),
    # the report reads a learned domain's predicates only, which a cut half-way keeps
    (DOMAIN, "truncated", "report"),
}


@pytest.fixture(scope="module")
def untouched_results(finished_run: Path, tmp_path_factory: pytest.TempPathFactory) -> Any:
    """What each command gives on an undamaged copy of the finished run."""
    found = {}
    for command in COMMANDS:
        run = copy_run(finished_run, tmp_path_factory.mktemp("untouched") / "run")
        code, stderr, results = run_command(command, run, run.parent / "out")
        assert code == 0, (command, stderr[-2000:])
        found[command] = results
    return found


@pytest.mark.parametrize(("name", "kind"), list(DAMAGES), ids=[f"{n}: {k}" for n, k in DAMAGES])
def test_every_damage_is_refused_in_one_line_by_every_command_that_meets_it(
    finished_run: Path, untouched_results: Any, tmp_path: Path, name: str, kind: str
) -> None:
    """Each kind of damage to each file, through each of the five commands that read run
    folders and meet that file (it reads it, or the damage is to the folder's layout,
    which every command checks): one ``apl: error:`` line naming the file, exit code 2,
    no file changed and nothing written; harmless damage gives the untouched results."""
    met = [c for c in COMMANDS if reads(c, name, kind)]
    assert met
    for command in met:
        run = copy_run(finished_run, tmp_path / command.replace(" ", "-") / "run")
        DAMAGES[(name, kind)](run)
        where = f"{kind} of {name}"
        outcome = check_command(
            command, run, run.parent / "out", run / name, untouched_results[command], where
        )
        wanted = "equal" if (name, kind, command) in HARMLESS else "refused"
        assert outcome == wanted, f"{where}: {command} {outcome}"


@pytest.mark.parametrize("kind", list(HUMAN_DAMAGES))
def test_damaged_human_answers_are_refused_in_one_line(
    finished_run: Path, tmp_path: Path, kind: str
) -> None:
    """human_answers.jsonl, which a run whose expert is a person reads when it is built
    (``--resume`` and ``plan --run``), holding a line that is JSON but not an answer."""
    for command in ("resume", "plan --run"):
        run = copy_run(finished_run, tmp_path / command.replace(" ", "-") / "run")
        as_human_run(run)
        with (run / ANSWERS).open("ab") as handle:
            handle.write(HUMAN_DAMAGES[kind])
        code, stderr, _ = run_command(command, run, run.parent / "out")
        error = one_line_error(Result(code, "", stderr))
        assert f"{run / ANSWERS}:2: " in error, error


def test_a_human_run_with_good_answers_reads_them(finished_run: Path, tmp_path: Path) -> None:
    """The human-expert copy those damages are made in is itself read (so that what
    refuses them is the damage), and a last line cut short by a kill is asked again."""
    run = copy_run(finished_run, tmp_path / "run")
    as_human_run(run)
    with (run / ANSWERS).open("ab") as handle:
        handle.write(b'{"state": "ab", "atom": "Cov')
    code, stderr, _ = run_command("plan --run", run, tmp_path / "out")
    assert code == 0, stderr[-2000:]


def test_results_add_refuses_a_link_to_a_copy_of_the_domain(
    finished_run: Path, tmp_path: Path
) -> None:
    """A learned/domain.pddl that is a link is refused even when its target is a valid
    domain: results add copies only the run's own files, never a link's target."""
    run = copy_run(finished_run, tmp_path / "run")
    DAMAGES[(DOMAIN, "a link to a copy of itself")](run)
    error = one_line_error(apl_here("results", "add", run, "--results", tmp_path / "results"))
    assert f"{run / DOMAIN}: is a symbolic link" in error, error
    assert not (tmp_path / "results").exists() or not any((tmp_path / "results").rglob("*.pddl"))


def test_the_summary_names_no_path_of_the_machine(finished_run: Path, tmp_path: Path) -> None:
    """summary.json holds no absolute path (it used to hold the run folder's as
    ``source``); the committed cells that still have one read as before."""
    run = copy_run(finished_run, tmp_path / "run")
    assert apl_here("results", "add", run, "--results", tmp_path / "results").returncode == 0
    (summary,) = (tmp_path / "results").rglob("summary.json")
    text = summary.read_text()
    assert str(tmp_path) not in text and "source" not in json.loads(text), text
    committed = ROOT / "results" / "pickplace1d" / "main" / "seed0"
    assert "source" in json.loads((committed / "summary.json").read_text())
    cell = Path(shutil.copytree(committed, tmp_path / "cells" / "pickplace1d" / "main" / "seed0"))
    done = apl_here("report", cell, "--out", tmp_path / "report")
    assert done.returncode == 0, done.stderr[-2000:]
    listed = apl_here("results", "list", "--results", ROOT / "results")
    assert listed.returncode == 0 and "pickplace1d/main/seed0  1000 transitions" in listed.stdout
