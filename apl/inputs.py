"""Reading a file the user names on the command line: a config, an edited PDDL domain.

Such a path may be anything: ``/dev/zero``, a FIFO nobody writes to, a folder, a file of
gigabytes. Read naively, the first two never end. :func:`read_input` reads only a regular
file (a symbolic link to one is fine: the user named it), without blocking on open, and
no more than a cap, so every such input is either read or refused at once.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from apl.runfiles import describe_mode

#: the largest config or PDDL file read, in bytes; apl's own are a few kB
INPUT_LIMIT = 16 * 2**20


class InputError(ValueError):
    """A file that cannot be read as input; the message says why, without the path."""


def read_input(path: Path, cap: int = INPUT_LIMIT) -> bytes:
    """The bytes of the regular file ``path``; :class:`InputError` for a missing or
    unreadable file, anything else than a regular file, or one larger than ``cap``."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as err:
        raise InputError(f"cannot read: {err.strerror or err}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise InputError(f"is {describe_mode(mode)}; give a file")
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(cap + 1)
    finally:
        os.close(fd)
    if len(data) > cap:
        raise InputError(f"is larger than {cap // 2**20} MB; give a file apl could have written")
    return data
