"""Which build of apl made a run, recorded in the run folder when it starts and resumes.

A results cell says which commit produced it. Reading the commit when the cell is added
names the checkout that *added* it, which is another build when runs made in one
checkout are added from another (a background clone's runs added on main, say). So the
loop writes ``build.json`` into the run folder when it starts, and adds an entry each time
the run is resumed (a resume may be on a newer build)::

    {"commit": "c5f1951", "dirty": false, "started": "2026-12-18T10:05:35+00:00",
     "resumed": [{"commit": "d00dad1", "dirty": false, "at": "..."}]}
"""

from __future__ import annotations

import json
import subprocess
from datetime import datetime
from pathlib import Path
from typing import Any

from apl.io import atomic_write_json


def build_commit() -> tuple[str | None, bool | None]:
    """apl's ``git rev-parse --short HEAD`` and whether tracked files differ from it;
    (None, None) outside a git checkout (an installed wheel)."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=here, capture_output=True,
            text=True, timeout=10, check=True,
        ).stdout.strip()  # fmt: skip
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
            capture_output=True, text=True, timeout=30, check=True,
        ).stdout  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return None, None
    return head or None, bool(status.strip())


def _now() -> str:
    return datetime.now().astimezone().isoformat(timespec="seconds")


def record_start(path: Path) -> None:
    """Write ``build.json`` for a run starting now."""
    commit, dirty = build_commit()
    atomic_write_json(path, {"commit": commit, "dirty": dirty, "started": _now(), "resumed": []})


def record_resume(path: Path) -> None:
    """Add this build to ``build.json``'s resumes (a run older than the file gets one
    without its start build)."""
    data = read(path) or {"commit": None, "dirty": None, "started": None, "resumed": []}
    commit, dirty = build_commit()
    data.setdefault("resumed", []).append({"commit": commit, "dirty": dirty, "at": _now()})
    atomic_write_json(path, data)


def read(path: Path) -> dict[str, Any] | None:
    """``build.json`` as written, or None when the run has none (a run older than it) or
    it cannot be read."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None
