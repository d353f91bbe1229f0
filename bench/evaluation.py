"""CPU seconds of one evaluation of a learning run's models, and a digest of its outcomes.

Plans the run's first ``--tasks`` test tasks as ``apl plan --run`` does, with a timeout far
above what the sample budget allows (``--timeout``, default 1,000 CPU s), so that the
budget (``max_samples``), not the machine's load, decides every task. Then two builds
given the same run folder must agree on everything but time: the digest (SHA-256 of each
task's outcome, plan and continuous actions) says whether they do, and the CPU seconds
(of the evaluation alone, start-up excluded) say which is faster. This is how an
evaluation shortcut is checked to be exact
(docs/notes/2026-12-21-performance-s18-evaluation-shortcuts.md).

    python bench/evaluation.py RUN [--tasks 12] [--timeout 1000] [--repeats 1]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import time
from pathlib import Path

import torch

from apl.api import load_run
from apl.config import MAX_SAMPLES
from apl.planning.bilevel import BilevelConfig


def digest(outcomes: list[dict[str, object]]) -> str:
    """What two builds must agree on: every outcome without its seconds."""
    kept = [{k: v for k, v in o.items() if k != "seconds"} for o in outcomes]
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()


def measure(run_dir: Path, tasks: int, timeout: float, repeats: int) -> dict[str, object]:
    """Evaluate ``repeats`` times; the CPU seconds of each, the outcome and its digest."""
    bilevel = BilevelConfig(timeout=timeout, max_samples=MAX_SAMPLES)
    cpu, digests = [], set()
    with load_run(run_dir, bilevel=bilevel) as run:
        for _ in range(repeats):
            start = time.process_time()
            summary = run.evaluate(tasks)
            cpu.append(round(time.process_time() - start, 2))
            data = summary.to_json(with_outcomes=True)
            digests.add(digest(data["outcomes"]))
    return {
        "run": str(run_dir),
        "tasks": tasks,
        "solved": summary.solved,
        "timeouts": summary.timeouts,
        "cpu_s": cpu,
        "digest": digests.pop() if len(digests) == 1 else sorted(digests),
        "load_average": round(os.getloadavg()[0], 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="a learning run's folder (apl learn --out)")
    parser.add_argument("--tasks", type=int, default=12)
    parser.add_argument("--timeout", type=float, default=1000.0)
    parser.add_argument("--repeats", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(json.dumps(measure(args.run, args.tasks, args.timeout, args.repeats)))


if __name__ == "__main__":
    main()
