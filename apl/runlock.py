"""One owner per run folder: a lock held for the life of ``apl learn``, ``--resume`` or a
sweep cell; and a lock held while a cell is added to a results folder.

Two processes writing one run folder interleave its files: a run of seed 4 started on a
folder where seed 3 was running would end with seed 4's config and seed 3's checkpoint
and metrics. The lock is an ``flock`` on ``RUN/.apl.lock``, which the system
releases when its process ends, however it ends, so a killed run never leaves a stale
lock. While the folder is owned the file holds the owner's pid, for the refusal's
message; on release it holds again what it held before, so a command refused after
taking the lock (a damaged checkpoint) leaves every file as it was.

Only a folder of apl's own is taken (:mod:`apl.owned`): a new or empty folder, marked as a
run folder before anything else is written, or one an earlier build made. A folder of the
user's is refused before anything is written there, and so is a run folder where a file or
folder apl writes is a symbolic link (it would write through the link).
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from apl.owned import Kind, claim, open_no_follow, refuse_links
from apl.rundir import RunDir

#: the most bytes of the lock file kept to be put back on release (it holds a pid)
_LOCK_BYTES = 4096


def _legacy_run(folder: Path) -> bool:
    """A run folder made before the marker: its config.json with the checkpoint.json,
    build.json or lock apl writes beside it, or only the lock and log a run writes first."""
    files = RunDir(folder)
    beside = (files.checkpoint, files.build, files.lock)
    if files.config.is_file() and any(p.is_file() for p in beside):
        return True
    return {p.name for p in folder.iterdir()} <= {files.lock.name, files.log.name}


#: a run folder, the ``--out`` of ``apl learn``
RUN = Kind("run", "--out", _legacy_run)


class RunLockError(ValueError):
    """The folder is another process's run; the message says which."""


def _in_use(run_dir: Path, fd: int) -> RunLockError:
    holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
    return RunLockError(
        f"{run_dir} is in use by apl process {holder}; wait for it to finish or "
        "stop it, then try again (resume a run with --resume)"
    )


@contextmanager
def own(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir``'s lock inside the block; refuse a folder that is not apl's own run
    folder, one where apl would write through a link, and one another process owns."""
    claim(run_dir, RUN)
    refuse_links(run_dir, RunDir(run_dir).written())
    fd = open_no_follow(RunDir(run_dir).lock, os.O_RDWR | os.O_CREAT)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise _in_use(run_dir, fd) from None
        before = os.pread(fd, _LOCK_BYTES, 0)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            os.ftruncate(fd, 0)
            os.pwrite(fd, before, 0)
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def check_free(run_dir: Path) -> None:
    """Refuse ``run_dir`` when another process owns it now (takes the lock only for an
    instant, and writes nothing): a sweep checks its cells before it starts any."""
    try:
        fd = os.open(RunDir(run_dir).lock, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:  # no lock file, nobody holds it; a link: own() refuses it
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _in_use(run_dir, fd) from None
    finally:
        os.close(fd)


@contextmanager
def held(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on the existing ``folder`` itself inside the block, waiting
    for another holder to leave it (the flock is on the folder's own descriptor, so no
    file is added): what makes ``apl results add`` atomic when two run at once."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
