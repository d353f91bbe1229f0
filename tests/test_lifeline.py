"""No process apl starts outlives the process that started it (apl.lifeline).

A sweep's Dask nanny SIGKILLs a worker that is slow to stop; its forked evaluation child
and that child's planner process then ran on for minutes with init as their parent.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.test_planners import alive, wait_dead

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"), reason="the kernel's parent-death signal is Linux's"
)

#: a parent that starts a child doing ``what``, records the child's pid, and is SIGKILLed
PARENT = """\
import os, signal, sys, time
from pathlib import Path
what, record = sys.argv[1], Path(sys.argv[2])
if what == "background":
    from apl.background import Background
    job = Background(lambda: time.sleep(1000))
    record.write_text(str(job._pid))
    time.sleep(1000)  # until killed: ending would cancel the job
else:  # a command planner that records its own pid, then sleeps
    from apl.plugins.planners.command import CommandPlanner
    from apl.testing.planners import DOMAIN, SOLVABLE
    body = "import os, sys, time; open(sys.argv[1], 'w').write(str(os.getpid())); time.sleep(1000)"
    planner = CommandPlanner(
        f"{sys.executable} -c {body!r} {record} {{domain}} {{problem}} {{plan}}"
    )
    planner.solve(DOMAIN, SOLVABLE, max_plans=1, timeout=600)
"""


@pytest.mark.parametrize("what", ["background", "planner"])
def test_a_child_dies_with_the_process_that_started_it(tmp_path: Path, what: str) -> None:
    record = tmp_path / "pid"
    parent = subprocess.Popen([sys.executable, "-c", PARENT, what, str(record)])
    deadline = time.monotonic() + 60
    while not (record.is_file() and record.read_text()) and time.monotonic() < deadline:
        time.sleep(0.05)
    child = int(record.read_text())
    assert alive(child)
    parent.kill()  # SIGKILL: no handler of the parent's runs
    parent.wait()
    assert not wait_dead({child}), f"the {what} child {child} outlived its parent"
