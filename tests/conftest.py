"""Test-session set-up shared by every test module.

``apl`` commands run under ``PYTHONHASHSEED=0`` and execute themselves again when started
without it (``apl.cli.entry``); the commands the tests start as subprocesses inherit it
from here, so they do not pay for a second start.
"""

from __future__ import annotations

import os

from apl.cli.entry import HASH_SEED

os.environ["PYTHONHASHSEED"] = HASH_SEED
