"""The folders apl writes, and how it tells a folder of its own from a user's.

apl writes four kinds of folder: a run folder (``apl learn --out``, each cell of a sweep),
a plan folder (``apl plan --out``), a report folder (``apl report --out``) and a results
folder (``apl results add --results``, ``apl sweep --results``). Before writing one it
checks (:func:`check`, :func:`claim`) that the folder is new, empty, or of that kind:

* a folder apl made holds the marker ``.apl-folder``, which apl writes into the new or
  empty folder before anything else: a JSON object naming the kind, ``{"apl": "run"}``;
* a folder an earlier build made, before the marker, is known by what only apl writes
  there (each kind's ``legacy`` test); apl adds no marker to it.

Any other folder that holds files is refused in one line naming some of them, before
anything is written; so is a folder of another kind (a report folder as ``--out`` of
``apl plan``). Inside a folder of its own apl writes no file through a symbolic link: a
link where apl writes is refused (:func:`refuse_links`) rather than followed or replaced.
"""

from __future__ import annotations

import json
import os
import stat
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from apl.io import atomic_write_bytes

#: the marker file of a folder apl made
MARKER = ".apl-folder"
#: the most bytes a marker holds; a bigger file is not apl's marker
_MARKER_BYTES = 256


class FolderError(ValueError):
    """A folder apl will not write: not its own, of another kind, or holding a link."""


@dataclass(frozen=True)
class Kind:
    """A kind of folder apl writes: its marker's name for it, the option that names such
    a folder, and how to know one an earlier build made, without the marker."""

    name: str
    option: str
    legacy: Callable[[Path], bool]

    @property
    def what(self) -> str:
        """How a refusal names the kind: ``an apl run folder``."""
        return f"an apl {self.name} folder"


def marked_kind(folder: Path) -> str | None:
    """The kind ``folder``'s marker names; None without a marker that apl could have written
    (a link, a folder, a big or garbled file is no marker)."""
    path = folder / MARKER
    try:
        info = os.lstat(path)
        if not stat.S_ISREG(info.st_mode) or info.st_size > _MARKER_BYTES:
            return None
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
        with os.fdopen(fd, "rb") as handle:
            data = json.loads(handle.read(_MARKER_BYTES))
    except (OSError, ValueError):
        return None
    kind = data.get("apl") if isinstance(data, dict) else None
    return kind if isinstance(kind, str) else None


def _entries(folder: Path) -> list[str]:
    try:
        return sorted(p.name for p in folder.iterdir())
    except OSError as err:
        raise FolderError(f"{folder}: cannot read it: {err.strerror or err}") from None


def check(folder: Path, kind: Kind) -> bool:
    """Whether ``folder`` is new or empty (True) or a ``kind`` folder apl wrote (False);
    a :class:`FolderError` saying what to do otherwise. Writes nothing."""
    if not folder.exists():
        if folder.is_symlink():
            raise FolderError(
                f"{folder} is a symbolic link to nothing; give an existing folder or a new "
                f"path as {kind.option}"
            )
        return True
    if not folder.is_dir():
        raise FolderError(f"{folder} is a file, not a folder; give another {kind.option}")
    entries = _entries(folder)
    if not entries:
        return True
    marked = marked_kind(folder)
    if marked == kind.name:
        return False
    if marked is not None:
        raise FolderError(
            f"{folder} is an apl {marked} folder, not {kind.what}; give another {kind.option}"
        )
    if kind.legacy(folder):
        return False
    shown = ", ".join(entries[:3]) + (", ..." if len(entries) > 3 else "")
    raise FolderError(
        f"{folder} holds files that are not {kind.what} ({shown}); give a new or empty "
        f"folder as {kind.option}"
    )


def claim(folder: Path, kind: Kind) -> None:
    """Make sure ``folder`` is apl's to write as a ``kind`` folder (:func:`check`); a new
    or empty folder is made and marked, its marker first."""
    if check(folder, kind):
        folder.mkdir(parents=True, exist_ok=True)
        mark(folder, kind)


def mark(folder: Path, kind: Kind) -> None:
    """Write ``folder``'s marker (atomically: a rename never follows a link)."""
    atomic_write_bytes(folder / MARKER, json.dumps({"apl": kind.name}).encode() + b"\n")


def refuse_links(folder: Path, written: Iterable[Path]) -> None:
    """Refuse ``folder`` when any path apl writes there is a symbolic link, or a folder of
    them holds one anywhere inside: writing would follow the link out of the folder."""
    for path in written:
        if path.is_symlink():
            _refuse_link(folder, path)
        if path.is_dir():
            for root, dirs, files in os.walk(path):  # does not follow links
                for name in sorted(dirs + files):
                    if (Path(root) / name).is_symlink():
                        _refuse_link(folder, Path(root) / name)


def _refuse_link(folder: Path, link: Path) -> None:
    raise FolderError(
        f"{link} is a symbolic link; apl writes nothing in {folder} through a link: replace "
        "it with the file or folder itself, or use another folder"
    )


def open_no_follow(path: Path, flags: int, mode: int = 0o644) -> int:
    """``os.open`` that refuses a symbolic link at ``path`` in one line (``O_NOFOLLOW``)."""
    try:
        return os.open(path, flags | os.O_NOFOLLOW, mode)
    except OSError as err:
        if path.is_symlink():
            raise FolderError(
                f"{path} is a symbolic link; apl writes nothing through a link: replace it "
                "with the file itself"
            ) from None
        raise FolderError(f"{path}: cannot open it: {err.strerror or err}") from None
