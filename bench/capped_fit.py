"""CPU seconds of one default ensemble fit that runs to its iteration cap.

Run: ``python bench/capped_fit.py [--rows 666] [--repeats 3]``; to compare two builds, run
it from each checkout (it imports the ``apl`` installed in the running interpreter).

Late in a PickPlace1D ``main`` run, every ``Covers`` fit runs to the L-BFGS cap: the
active learner's rows crowd the class boundary, and the per-row tolerance is out of reach
(docs/performance.md, session 13). This fits the default ``MLPEnsemble`` (10 bootstrap
members, L-BFGS, its default cap) on ``--rows`` expert-labelled ``Covers`` atoms of
demonstration states (bench/classifiers.py's data), with the least tolerance allowed, so
that every member runs to the cap as those fits do. The figure is the best of
``--repeats`` fits, in CPU seconds of this process (a shared machine's waiting excluded),
one torch thread, after a warm-up fit.

A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from classifiers import covers_data

from apl.learning.threads import single_thread
from apl.plugins.classifiers.neural import MLPEnsemble


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rows", type=int, default=666)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    X, y = covers_data(args.rows)
    cpu = []
    with single_thread():
        for attempt in range(args.repeats + 1):
            model = MLPEnsemble(random_state=3, tol=5e-324)
            start = time.process_time()
            model.fit(X, y)
            if attempt:  # the first fit warms torch up
                cpu.append(time.process_time() - start)
    print(
        f"{args.rows} rows, {model.n_members} members, {model.n_iter_} iterations: "
        f"best CPU s {min(cpu):.2f} of {args.repeats} (mean training loss "
        f"{float(np.mean(model.train_loss_)):.4f})"
    )


if __name__ == "__main__":
    main()
