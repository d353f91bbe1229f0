"""CPU seconds of one default ensemble fit that runs to its iteration cap.

Run: ``python bench/capped_fit.py [--rows 666] [--repeats 3] [--n-jobs 2]``; to compare
two builds, run it from each checkout (it imports the ``apl`` installed in the running
interpreter).

Late in a PickPlace1D ``main`` run, every ``Covers`` fit runs to the L-BFGS cap: the
active learner's rows crowd the class boundary, and the per-row tolerance is out of reach
(docs/notes/2026-12-18-performance-s13-protocol-runs-cap-400.md). This fits the default
``MLPEnsemble`` (10 bootstrap members, L-BFGS, its default cap) on ``--rows``
expert-labelled ``Covers`` atoms of demonstration states (bench/classifiers.py's data),
with the least tolerance allowed, so that every member runs to the cap as those fits do.
The figures are the best of ``--repeats`` fits, after a warm-up fit: wall seconds, and CPU
seconds of this process and of the forked child that trains half the members when
``--n-jobs`` is 2 (the default; a shared machine's waiting is in the wall time only).

A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import resource
import time

import numpy as np
from classifiers import covers_data

from apl.learning.threads import single_thread
from apl.plugins.classifiers.neural import MLPEnsemble


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rows", type=int, default=666)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--n-jobs", type=int, default=2, help="the ensemble's n_jobs")
    args = parser.parse_args()
    X, y = covers_data(args.rows)
    wall, cpu = [], []
    with single_thread():
        for attempt in range(args.repeats + 1):
            model = MLPEnsemble(random_state=3, tol=0.0, n_jobs=args.n_jobs)
            start, start_cpu = time.perf_counter(), _cpu()
            model.fit(X, y)
            if attempt:  # the first fit warms torch up
                wall.append(time.perf_counter() - start)
                cpu.append(_cpu() - start_cpu)
    print(
        f"{args.rows} rows, {model.n_members} members, {model.n_iter_} iterations, "
        f"n_jobs {args.n_jobs}: best wall s {min(wall):.2f}, CPU s {min(cpu):.2f} of "
        f"{args.repeats} (mean training loss {float(np.mean(model.train_loss_)):.4f})"
    )


def _cpu() -> float:
    """CPU seconds of this process and of its children that have ended."""
    return sum(
        usage.ru_utime + usage.ru_stime
        for usage in map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))
    )


if __name__ == "__main__":
    main()
