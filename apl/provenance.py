"""Which build of apl made a run, recorded in the run folder when it starts and resumes.

A results cell says which commit produced it. Reading the commit when the cell is added
names the checkout that *added* it, which is another build when runs made in one
checkout are added from another (a background clone's runs added on main, say). So the
loop writes ``build.json`` into the run folder when it starts, and adds an entry each time
the run is resumed (a resume may be on a newer build)::

    {"commit": "c5f1951", "dirty": false, "started": "2026-12-18T10:05:35+00:00",
     "platform": "AuthenticAMD/AVX512/Haswell", "cpu": "AMD EPYC (family 26)",
     "resumed": [{"commit": "d00dad1", "dirty": false, "at": "...", "platform": "..."}]}

The platform is there because the build alone does not fix a run's numbers: the fits'
matrix products round as the BLAS kernels do, and OpenBLAS picks those by the core it
detects (a Zen 5 runs its Haswell kernels, a Zen 4 its SkylakeX ones), so two machines
with the same build and seed part ways within a few episodes (tests/test_pinned_metrics.py
shows one such pair). A run resumed on another platform is still a valid run, but not
the one an uninterrupted run would have been; its ``build.json`` shows that.
"""

from __future__ import annotations

import subprocess
from datetime import datetime
from functools import cache
from pathlib import Path
from typing import Any

import numpy  # noqa: F401  (loads the OpenBLAS whose core threadpoolctl reads)
import threadpoolctl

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


def _cpuinfo() -> dict[str, str]:
    """The first processor's fields in /proc/cpuinfo; empty where there is none."""
    fields: dict[str, str] = {}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return fields
    for line in text.splitlines():
        if not line.strip():
            break
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    return fields


@cache
def platform() -> str:
    """What decides the rounding of a run's numbers here: the processor's vendor, the
    instruction set torch's kernels use and the core whose kernels numpy's OpenBLAS runs,
    as ``AuthenticAMD/AVX512/Haswell``."""
    import torch  # here: `apl results` and `apl report` need no torch otherwise

    vendor = _cpuinfo().get("vendor_id", "unknown")
    cores = [
        str(lib.get("architecture"))
        for lib in threadpoolctl.threadpool_info()
        if lib.get("internal_api") == "openblas"
    ]
    return "/".join([vendor, torch.backends.cpu.get_cpu_capability(), *cores[:1]])


def cpu() -> str:
    """The processor's model name and family, for a reader: ``AMD EPYC (family 26)``."""
    info = _cpuinfo()
    return f"{info.get('model name', 'unknown')} (family {info.get('cpu family', '?')})"


def _now() -> str:
    return datetime.now().astimezone().isoformat(timespec="seconds")


def record_start(path: Path) -> None:
    """Write ``build.json`` for a run starting now."""
    commit, dirty = build_commit()
    atomic_write_json(path, {
        "commit": commit, "dirty": dirty, "started": _now(), "platform": platform(),
        "cpu": cpu(), "resumed": [],
    })  # fmt: skip


def record_resume(path: Path) -> None:
    """Add this build to ``build.json``'s resumes (a run older than the file gets one
    without its start build)."""
    data = read(path) or {"commit": None, "dirty": None, "started": None, "resumed": []}
    commit, dirty = build_commit()
    data.setdefault("resumed", []).append(
        {"commit": commit, "dirty": dirty, "at": _now(), "platform": platform(), "cpu": cpu()}
    )
    atomic_write_json(path, data)


def start_platform(path: Path) -> str | None:
    """The platform a run started on, from its ``build.json`` (None where not recorded)."""
    platform_name = (read(path) or {}).get("platform")
    return platform_name if isinstance(platform_name, str) else None


def per_part(recorded: dict[str, Any], key: str) -> list[Any]:
    """``key`` (``"commit"``, ``"platform"``) of each part of a run, the start's first
    (None for a part recorded before build.json held that key)."""
    return [recorded.get(key), *(r.get(key) for r in recorded.get("resumed", []))]


def read(path: Path) -> dict[str, Any] | None:
    """``build.json`` as written, or None when the run has none (a run older than it); one
    that is damaged (not JSON, a field of another type, a folder) is a
    :class:`~apl.runfiles.RunFileError` naming it, so that a resume never writes over it."""
    from apl.runfiles import build_record

    return build_record(path)
