"""One owner per run folder: a lock held for the life of ``apl learn``, ``--resume`` or a
sweep cell.

Two processes writing one run folder interleave its files: a run of seed 4 started on a
folder where seed 3 was running ended with seed 4's config and seed 3's checkpoint and
metrics (issue 16). The lock is an ``flock`` on ``RUN/.apl.lock``, which the system
releases when its process ends, however it ends, so a killed run never leaves a stale
lock; the file holds the owner's pid, for the refusal's message.

A folder that holds files but no ``config.json`` is not an apl run, and is refused
before anything is written there: starting a run in it would overwrite a ``metrics.jsonl``
of the user's and clean up temporaries that are not apl's.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from apl.rundir import RunDir

#: what a run folder holds before its config.json is written (the lock and the log)
_EARLY = {RunDir(Path()).lock.name, RunDir(Path()).log.name}


class RunLockError(ValueError):
    """The folder is another process's run, or not a run at all; the message says which."""


@contextmanager
def own(run_dir: Path) -> Iterator[None]:
    """Hold ``run_dir``'s lock inside the block; refuse a folder that is not an apl run."""
    if run_dir.exists() and not run_dir.is_dir():
        raise RunLockError(f"{run_dir} is a file, not a run folder; give another --out")
    if run_dir.is_dir() and not RunDir(run_dir).config.exists():
        foreign = sorted(p.name for p in run_dir.iterdir() if p.name not in _EARLY)
        if foreign:
            raise RunLockError(
                f"{run_dir} holds files that are not an apl run ({', '.join(foreign[:3])}"
                f"{', ...' if len(foreign) > 3 else ''}); give an empty or new folder as --out"
            )
    run_dir.mkdir(parents=True, exist_ok=True)
    fd = os.open(RunDir(run_dir).lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            raise RunLockError(
                f"{run_dir} is in use by apl process {holder}; wait for it to finish or "
                "stop it, then resume with --resume"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock
