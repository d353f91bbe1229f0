"""Atomic file writes: a temporary file, fsync, then rename, so a kill leaves the old file;
and the rule for names that name folders.

The temporary file sits beside its target as ``.<name>.<8 random characters>.tmp``. A
process killed mid-write (SIGKILL, power loss) leaves that file behind and the target
untouched; :func:`remove_temporaries` clears such leftovers, in the folders a run
writes, when it starts or resumes.
"""

from __future__ import annotations

import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any

#: the names :func:`atomic_write_bytes` gives its temporary files (tempfile's 8 characters)
_TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp$")
_FOLDER_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
#: how a name that names a folder may be spelled, as every refusal of one says it
FOLDER_NAME_RULE = "use letters, digits, '_', '-' and '.', starting with a letter or digit"


def is_folder_name(name: str) -> bool:
    """Whether ``name`` (a domain, an approach, a plugin) can name a folder inside another
    without leaving it: no separator, no ``..``, no leading dot (which would also hide it)."""
    return bool(_FOLDER_NAME.match(name)) and ".." not in name


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True) + "\n")


def remove_temporaries(*folders: Path) -> list[Path]:
    """Delete the temporary files that killed atomic writes left in ``folders``.

    Only one process may write a run folder at a time (apl.runlock), so any such file
    found when a run starts or resumes belongs to a write that never finished. Only the
    folders named are searched, not their subfolders, and a link is never followed: the
    caller names the folders it writes itself, so nothing of the user's is deleted.
    Returns the files removed.
    """
    found: list[Path] = []
    for folder in folders:
        if folder.is_symlink() or not folder.is_dir():
            continue
        found += sorted(
            p for p in folder.iterdir()
            if _TEMPORARY.match(p.name) and not p.is_symlink() and p.is_file()
        )  # fmt: skip
    for path in found:
        path.unlink(missing_ok=True)
    return found
