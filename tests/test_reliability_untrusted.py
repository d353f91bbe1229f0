"""Nothing runs that was not asked for: plugins, run directories and planner paths.

A researcher runs ``apl`` in folders they did not write and on run directories others
shared. These tests plant hostile files and show that none of them runs: a plugin file in
the current directory (or one shadowing a module apl imports) is never imported; pickles
planted in a run directory, as its checkpoint or as model files, are refused or never
opened (each pickle's payload would create a marker file, and none exists afterwards);
a planner path full of shell syntax reaches the planner as one argument; and a domain name
that would lead a run directory elsewhere is refused before anything is written.

Plugins do load from where the user points: ``--plugins DIR`` and ``APL_PLUGIN_PATH``. A
run folder's own code (the plugin folders its plugins.json records, a classifier module
outside scikit-learn, a command planner) runs only with ``--trust-run``.
"""

from __future__ import annotations

import json
import os
import pickle
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from reliability_support import apl_here, learn_in_process, one_line_error

from apl.report.covers import load as load_snapshot
from apl.sweep import SweepError, check_name, parse_list

#: a drop-in plugin, and modules named like ones apl imports, each leaving a marker on import
HOSTILE = {
    "evil.py": "import apl.registry\n\n"
    "@apl.registry.plugin('classifiers', 'evil')\nclass Evil:\n    pass\n",
    "typer.py": "",
    "numpy.py": "",
    "torch.py": "",
    "sitecustomize.py": "",
    "plugins/evil.py": "",
}


def _plant_hostile(folder: Path, markers: Path) -> None:
    for name, body in HOSTILE.items():
        path = folder / name
        path.parent.mkdir(parents=True, exist_ok=True)
        marker = markers / name.replace("/", "_")
        path.write_text(f"open({str(marker)!r}, 'w').close()\n{body}")


class _Payload:
    """Unpickling this creates ``marker``: the proof that a pickle was executed."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (str(self.marker), "w"))


def _malicious_pickle(marker: Path) -> bytes:
    return pickle.dumps(_Payload(marker))


def test_the_payload_really_runs_when_unpickled(tmp_path: Path) -> None:
    """The control: the planted pickles below would leave their marker if loaded."""
    marker = tmp_path / "ran"
    pickle.loads(_malicious_pickle(marker)).close()
    assert marker.exists()


# --- plugins ------------------------------------------------------------------------------


def test_files_in_the_current_directory_are_never_imported(tmp_path: Path) -> None:
    """Through the installed ``apl`` script, as a user runs it (``python -m`` would put the
    current directory on sys.path: that is Python's rule for -m, not apl's)."""
    script = Path(sys.executable).parent / "apl"
    assert script.exists(), "the apl console script is not installed: pip install -e ."
    work, markers = tmp_path / "work", tmp_path / "markers"
    markers.mkdir()
    _plant_hostile(work, markers)
    env = {k: v for k, v in os.environ.items() if k not in ("APL_PLUGIN_PATH", "PYTHONPATH")}
    result = subprocess.run(
        [str(script), "plugins"], cwd=work, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert "evil" not in result.stdout
    assert not list(markers.iterdir())


@pytest.mark.parametrize("how", ["--plugins", "APL_PLUGIN_PATH"])
def test_plugins_load_from_the_folders_the_user_names(tmp_path: Path, how: str) -> None:
    folder, markers = tmp_path / "mine", tmp_path / "markers"
    markers.mkdir()
    _plant_hostile(folder, markers)
    if how == "--plugins":
        result = apl_here("plugins", "--plugins", folder)
    else:
        result = apl_here("plugins", env={"APL_PLUGIN_PATH": str(folder)})
    assert result.returncode == 0, result.stderr
    assert "evil" in result.stdout and "file " + str(folder / "evil.py") in result.stdout
    # every .py file of the named folder is a plugin file; its subfolders are not
    assert "plugins_evil.py" not in {p.name for p in markers.iterdir()}


def test_a_plugin_name_that_could_leave_a_folder_is_not_registered(tmp_path: Path) -> None:
    """Plugin names reach config files and (domains) run folder names."""
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "sneaky.py").write_text(
        "from apl.registry import plugin\n"
        "from apl.domains.pickplace1d import PickPlace1D\n"
        "@plugin('domains', '../../outside')\n"
        "class Outside(PickPlace1D): pass\n"
        "@plugin('domains', 'fine_name')\n"
        "class Fine(PickPlace1D): pass\n"
    )
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 2, result.stderr  # a broken plugin is an error
    assert "fine_name" in result.stdout
    assert result.stderr.strip().splitlines() == [
        f"apl: error: plugin file {folder / 'sneaky.py'} has an invalid domain name "
        "'../../outside', not registered; use letters, digits, '_', '-' and '.', starting "
        "with a letter or digit"
    ]
    refused = apl_here("learn", "--plugins", folder, "--domain", "../../outside")
    assert refused.returncode == 2 and not (tmp_path.parent / "outside").exists()


# --- pickles in run directories -----------------------------------------------------------


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("shared") / "run"
    learn_in_process(path)
    return path


@pytest.fixture
def shared_run(finished_run: Path, tmp_path: Path) -> Path:
    """A copy of a finished run, as a colleague might have sent it."""
    return Path(shutil.copytree(finished_run, tmp_path / "run"))


@pytest.mark.parametrize("name", ["checkpoint.json", "config.json"])
@pytest.mark.parametrize("command", ["plan", "resume"])
def test_a_pickle_in_place_of_a_run_file_is_refused_unexecuted(
    shared_run: Path, tmp_path: Path, name: str, command: str
) -> None:
    marker = tmp_path / "payload-ran"
    (shared_run / name).write_bytes(_malicious_pickle(marker))
    args = ["plan", "--run", shared_run] if command == "plan" else ["learn", "--resume", shared_run]
    error = one_line_error(apl_here(*args))
    assert f"{shared_run / name}:1: not UTF-8 text" in error, error
    assert not marker.exists()


def test_pickled_model_files_in_a_run_are_never_opened(shared_run: Path, tmp_path: Path) -> None:
    marker = tmp_path / "payload-ran"
    payload = _malicious_pickle(marker)
    (shared_run / "models").mkdir()
    for name in ("models/sampler_Pick0.pt", "models/Covers.pkl", "learned/models.pickle"):
        (shared_run / name).write_bytes(payload)
    snapshot = shared_run / "snapshots" / "Covers_ep0009.npz"
    np.savez(snapshot, mean=np.array([_Payload(marker)], dtype=object))
    assert apl_here("plan", "--run", shared_run, "--tasks", "2").returncode == 0
    assert apl_here("learn", "--resume", shared_run).returncode == 0
    with pytest.raises(ValueError, match="allow_pickle=False"):
        load_snapshot(snapshot)  # what ``apl report`` reads snapshots with
    assert not marker.exists()


# --- shell syntax in planner paths, path traversal in names --------------------------------


def test_a_planner_path_with_shell_syntax_reaches_the_planner_as_one_argument(
    tmp_path: Path,
) -> None:
    """End to end through ``apl plan``; tests/test_planners.py tests the planner itself."""
    folder = tmp_path / """x; rm -rf victim; echo 'single' "double" $HOME `id`"""
    folder.mkdir()
    victim = tmp_path / "victim"
    victim.mkdir()
    script = folder / "planner.py"
    script.write_text("import sys\nassert len(sys.argv) == 4, sys.argv\nsys.exit(5)\n")
    command = shlex.join([sys.executable, str(script)]) + " {domain} {problem} {plan}"
    result = apl_here(
        "plan", "--oracle", "--tasks", "1", "--planner", "command", "--planner-command", command
    )
    assert result.returncode == 0, result.stderr
    assert "exited with code 5" in result.stdout  # it ran, with its four arguments
    assert victim.is_dir()


@pytest.mark.parametrize("domain", ["../outside", "/tmp/elsewhere", "a/../../b", ".hidden"])
def test_a_domain_name_that_leaves_the_runs_folder_is_refused(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, domain: str
) -> None:
    monkeypatch.chdir(tmp_path)
    error = one_line_error(apl_here("learn", "--domain", domain))
    assert f"domain name {domain!r} cannot name a folder" in error
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["..", "../x", "a/b", ".x", "", "a\\b", "x/../../y"])
def test_sweep_cell_names_that_leave_their_folder_are_refused(name: str) -> None:
    with pytest.raises(SweepError, match="cannot name a folder"):
        check_name("approach", name)
    with pytest.raises(SweepError):
        parse_list("domain", f"pickplace1d,{name}" if name else ",")


def _edit_config(run: Path, **changes: object) -> None:
    path = run / "config.json"
    path.write_text(json.dumps({**json.loads(path.read_text()), **changes}))


@pytest.mark.parametrize(
    "command", [["plan", "--run", "RUN", "--tasks", "1"], ["learn", "--resume", "RUN"]]
)
def test_a_run_folder_runs_no_plugin_folder_it_records(
    shared_run: Path, tmp_path: Path, command: list[str]
) -> None:
    """A shared run whose plugins.json names a folder of its own, and whose config names a
    plugin found nowhere else: refused in one line saying what to pass, nothing imported,
    no file changed; with --trust-run the folder is imported."""
    marker = tmp_path / "ran"
    (shared_run / "p").mkdir()
    (shared_run / "p" / "x.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    (shared_run / "plugins.json").write_text(json.dumps({"folders": [str(shared_run / "p")]}))
    _edit_config(shared_run, classifier="nope")
    before = {p: p.read_bytes() for p in shared_run.rglob("*") if p.is_file()}
    args = [str(shared_run) if a == "RUN" else a for a in command]
    error = one_line_error(apl_here(*args))
    assert "classifier 'nope' from the plugin folders RUN/plugins.json records" in error, error
    assert f"pass --trust-run (or --plugins {shared_run / 'p'})" in error, error
    assert not marker.exists()
    assert {p: p.read_bytes() for p in shared_run.rglob("*") if p.is_file()} == before
    trusted = one_line_error(apl_here(*args, "--trust-run"))
    assert marker.exists() and "unknown classifier 'nope'" in trusted, trusted


def test_a_run_folder_imports_no_module_outside_scikit_learn(
    shared_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``"classifier": "sklearn:MODULE:X"`` in a shared run imports MODULE only with
    --trust-run; scikit-learn's own modules need no trust."""
    marker = tmp_path / "ran"
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sneaky.py").write_text(f"open({str(marker)!r}, 'w').close()\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    monkeypatch.delitem(sys.modules, "sneaky", raising=False)
    for name in ("sklearn:sneaky:Model", "sneaky:Model", "sklearn:sneaky.Model"):
        _edit_config(shared_run, classifier=name)
        error = one_line_error(apl_here("plan", "--run", shared_run, "--tasks", "1"))
        assert f"module 'sneaky' (classifier '{name}')" in error and "--trust-run" in error
        assert not marker.exists()
    one_line_error(apl_here("plan", "--run", shared_run, "--tasks", "1", "--trust-run"))
    assert marker.exists()
    _edit_config(shared_run, classifier="sklearn:sklearn.neighbors:KNeighborsClassifier")
    error = one_line_error(apl_here("plan", "--run", shared_run, "--tasks", "1"))
    assert "--trust-run" not in error, error  # refused for the changed config, not for trust


def test_a_resumed_run_runs_no_planner_command_it_records(shared_run: Path, tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    command = f"touch {shlex.quote(str(marker))} {{domain}} {{problem}} {{plan}}"
    _edit_config(shared_run, planner="command", planner_options={"command": command})
    error = one_line_error(apl_here("learn", "--resume", shared_run))
    assert "the planner command 'touch " in error and "--trust-run" in error, error
    assert not marker.exists()


def test_trust_run_goes_with_a_run(tmp_path: Path) -> None:
    png = tmp_path / "x.png"
    for args in (
        ["plan", "--oracle"],
        ["learn", "--out", tmp_path / "r"],
        ["render", "--out", png],
    ):
        error = one_line_error(apl_here(*args, "--trust-run"))
        assert "--trust-run goes with" in error, error
