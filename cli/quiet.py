"""What third-party libraries print that apl silences unless ``apl --verbose``: PyBullet's
"pybullet build time" banner (on stderr) and unified-planning's (and its engines') warnings."""

from __future__ import annotations

import ctypes
import importlib
import os
import sys
import warnings
from collections.abc import Iterator
from contextlib import contextmanager, suppress

#: the modules whose warnings are silenced: unified_planning and its engines (up_pyperplan, ...)
_UP_MODULES = r"(unified_planning|up_[a-z_]+)(\.|$)"


def quiet_third_party() -> None:
    """Silence unified-planning's warnings, and import PyBullet now with its banner silenced
    (it prints the banner, from C, when first imported; later imports print nothing)."""
    warnings.filterwarnings("ignore", module=_UP_MODULES)
    with _silenced():
        importlib.import_module("pybullet")


@contextmanager
def _silenced() -> Iterator[None]:
    """File descriptors 1 and 2 (stdout, stderr) go to the null device while the block
    runs; what C code buffered meanwhile is flushed there before they are restored."""
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:  # a descriptor is closed: there is nothing to silence
        yield
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        with suppress(OSError, AttributeError):  # fflush(NULL), where there is a C library
            ctypes.CDLL(None).fflush(None)
        for fd, copy in enumerate(saved, 1):
            os.dup2(copy, fd)
            os.close(copy)
        os.close(null)
