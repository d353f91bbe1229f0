"""A run folder has one owner, and a folder that is not a run is never written."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path

from reliability_support import APL, FAST_ARGS, apl, fast_toml, metrics, one_line_error

from apl.rundir import RunDir
from apl.runlock import RunLockError, own


def test_a_second_writer_is_refused_and_the_first_run_is_whole(tmp_path: Path) -> None:
    """Two ``apl learn`` on one ``--out`` (the issue's repro, seeds 3 and 4): the one that
    comes second is refused in one line naming the holder's pid, and the first run's
    files are all its own: its config's seed, and as many metrics lines as it evaluated."""
    toml = fast_toml(tmp_path)
    out = tmp_path / "mix"
    first = subprocess.Popen(
        [*APL, "learn", *FAST_ARGS, "--config", str(toml), "--seed", "3", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    while not (out / "config.json").exists():  # the first one owns the folder by now
        assert first.poll() is None and time.monotonic() < deadline, first.communicate()
        time.sleep(0.05)
    # paused while the second starts: on a fast machine this short run could otherwise end,
    # and let its lock go, before the second had imported apl
    first.send_signal(signal.SIGSTOP)
    try:
        second = apl("learn", *FAST_ARGS, "--config", toml, "--seed", "4", "--out", out)
    finally:
        first.send_signal(signal.SIGCONT)
    line = one_line_error(second)
    assert f"is in use by apl process {first.pid}" in line
    _, err = first.communicate(timeout=300)
    assert first.returncode == 0, err
    assert '"seed": 3' in (out / "config.json").read_text()
    assert len(metrics(out)) == 5  # 0 transitions, then 4 episodes of 3
    again = apl("learn", "--resume", out)  # the lock went with its process
    assert again.returncode == 0, again.stderr


def test_a_folder_that_is_not_a_run_is_refused_untouched(tmp_path: Path) -> None:
    """``--out`` naming a folder of the user's (a metrics.jsonl of theirs, a temporary-looking
    file in a subfolder) is refused before anything is written; every file stays as it was."""
    folder = tmp_path / "thesis"
    (folder / "sub").mkdir(parents=True)
    (folder / "metrics.jsonl").write_text("my own numbers\n")
    (folder / "sub" / ".thesis.tex.abcd1234.tmp").write_text("draft")
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    result = apl("learn", *FAST_ARGS, "--config", fast_toml(tmp_path), "--out", folder)
    line = one_line_error(result)
    assert "holds files that are not an apl run folder (metrics.jsonl, sub)" in line
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before


def test_the_lock_is_exclusive_within_one_process_too(tmp_path: Path) -> None:
    """A sweep's cells run as threads of one worker: two owners of one folder in one
    process are refused as well (flock locks open files, not processes)."""
    run = tmp_path / "run"
    with own(run):
        assert RunDir(run).lock.read_text().strip().isdigit()
        try:
            with own(run):
                raise AssertionError("a second owner was let in")
        except RunLockError as err:
            assert "is in use by apl process" in str(err)
    with own(run):  # released on leaving the block
        pass
