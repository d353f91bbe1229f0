"""Training time and peak memory of the 10-member MLP ensemble: batched against a loop.

Run: ``python bench/classifiers.py [--sizes 200 1000 5000] [--iterations 1000] [--repeats 3]``.

The data are PickPlace1D ``Covers`` atoms of demonstration states with the expert's labels
(4 features), as many as each size needs. Three ways to train the same ten members (same
member seeds, hence the same weights): "loop" one after another (ten
``MLPEnsemble(n_members=1)``); "batch10" all ten in one batch (one baddbmm per layer);
"default" as ``MLPEnsemble`` does by default, in batches of about 10,000 rows x members
(``batch_rows``). All run a fixed number of Adam steps on all n rows, with early stopping,
retries and class balancing turned off, so they do the same arithmetic.

Times are the best of ``--repeats`` runs, as wall-clock seconds and as the process's CPU
seconds: on a shared machine the wall clock also counts time spent waiting for a core, CPU
time does not. Each measurement runs in a fresh process, so that its peak resident memory
(``ru_maxrss``) is its own: "peak MiB" is that peak, "+MiB" its rise during training over
the process after imports, data and a two-step warm-up fit (torch's one-off start-up
memory). tracemalloc is not used: it does not see torch's allocator.

A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np

from apl.abstraction import groundings
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d.world import COVERS
from apl.plugins.classifiers.neural import MLPEnsemble

MEMBERS = 10


def covers_data(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``n`` expert-labelled Covers atoms of demonstration states."""
    domain = PickPlace1D()
    covers = domain.expert_interpretation()[COVERS]
    X: list[np.ndarray] = []
    y: list[bool] = []
    n_tasks = 50
    while len(X) < n:
        X, y = [], []
        for task in domain.sample_tasks("demo", n_tasks, seed=0):
            state = task.init
            for action in [None, *domain.demonstrate(task)]:
                if action is not None:
                    state = domain.simulate(state, action)
                combos = groundings(COVERS, state.objects)
                X += [state.vec(c) for c in combos]
                y += covers(state, combos).tolist()
        n_tasks *= 2
    return np.stack(X[:n]), np.array(y[:n], dtype=np.int64)


def _peak_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # KiB on Linux


def measure(n: int, mode: str, iterations: int, repeats: int) -> dict[str, float]:
    """One measurement, in this process: seconds and memory for training one ensemble."""
    X, y = covers_data(n)
    options = {
        "solver": "adam",  # a fixed number of Adam steps: the same arithmetic in every mode
        "max_iter": iterations,
        "patience": iterations + 1,
        "max_tries": 1,
        "fail_loss": float("inf"),
        "tol": 5e-324,  # the least tolerance allowed: no early stop unless every loss is 0
        "common_per_rare": None,  # every member trains on all n rows, as the sizes say
    }
    # warm up: torch loads kernels and allocator pools on first use; keep that out of "+MiB"
    MLPEnsemble(n_members=MEMBERS, **{**options, "max_iter": 2}).fit(X[:2], np.array([0, 1]))
    before = _peak_mib()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        if mode == "loop":
            for i in range(MEMBERS):
                MLPEnsemble(n_members=1, random_state=i, **options).fit(X, y)
        else:
            rows = {"batch10": MEMBERS * n, "default": 10_000}[mode]
            MLPEnsemble(n_members=MEMBERS, random_state=0, batch_rows=rows, **options).fit(X, y)
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return {
        "wall": min(wall),
        "cpu": min(cpu),
        "peak_mib": _peak_mib(),
        "rise_mib": _peak_mib() - before,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--sizes", nargs="+", type=int, default=[200, 1000, 5000])
    parser.add_argument("--iterations", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--measure", nargs=2, metavar=("N", "MODE"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        n, mode = int(args.measure[0]), args.measure[1]
        print(json.dumps(measure(n, mode, args.iterations, args.repeats)))
        return
    print(
        f"{MEMBERS}-member ensemble, {args.iterations} full-batch Adam steps, one torch thread, "
        f"best of {args.repeats}"
    )
    print(
        f"{'examples':>9}{'mode':>9}{'wall s':>9}{'CPU s':>8}{'CPU ms/step':>13}"
        f"{'peak MiB':>10}{'+MiB':>7}{'CPU speed-up':>14}"
    )
    for n in args.sizes:
        loop_cpu = 0.0
        for mode in ("loop", "batch10", "default"):
            out = subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--iterations",
                    str(args.iterations),
                    "--repeats",
                    str(args.repeats),
                    "--measure",
                    str(n),
                    mode,
                ],
                capture_output=True,
                text=True,
                check=True,
            )
            r = json.loads(out.stdout.strip().splitlines()[-1])
            loop_cpu = r["cpu"] if mode == "loop" else loop_cpu
            speed = f"{loop_cpu / r['cpu']:.1f}x" if mode != "loop" else ""
            print(
                f"{n:>9}{mode:>9}{r['wall']:>9.2f}{r['cpu']:>8.2f}"
                f"{1000 * r['cpu'] / args.iterations:>13.2f}{r['peak_mib']:>10.0f}"
                f"{r['rise_mib']:>7.1f}{speed:>14}"
            )


if __name__ == "__main__":
    main()
