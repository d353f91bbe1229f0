"""Wall time, peak memory and time split of one whole learning run (``apl learn``).

Runs the loop exactly as ``apl learn`` does (``build``, ``Run.start``, ``Run.explore``)
in a temporary run directory, and times three of its steps by wrapping them on this run's
objects, so the library carries no timing code:

* training: every ``Learner.retrain`` (classifiers, operators, samplers);
* exploration: every ``Run._episode`` (explorer and query policy, expert, simulator);
* evaluation: ``Run._evaluate`` and ``Run._settle``, the time the loop spends on
  evaluations: with ``background_eval`` (the default) each runs in a forked child beside
  the next episode, so this is starting it and waiting for what the episode did not
  cover; ``eval_compute_s`` sums the evaluations' own time (``wall_s`` of
  ``metrics.jsonl``), wherever they ran;
* other: the rest (run-directory writes, checkpoints, snapshots, start-up).

``fits_reused`` counts [reused, fitted] classifiers and samplers (apl/learning/cache.py).

Pin it to one core and one torch thread for figures comparable with docs/performance.md;
the machine's load average is printed, since a shared machine's timings are noisy.

    python bench/full_run.py [--domain pickplace1d] [--approach main] [--transitions 1000]
                             [--tasks 50] [--seed 0] [--classifier-option warm_start=true]
    python bench/full_run.py --smoke      # a tiny budget: the CI smoke test's run
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import torch

from apl.config import LearnConfig
from apl.loop import Run, build
from apl.registry import Registry

PHASES = ("training", "exploration", "evaluation")


class Timer:
    """Accumulated wall time and call count per phase."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self.calls = dict.fromkeys(PHASES, 0)

    def wrap(self, phase: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                self.seconds[phase] += time.perf_counter() - start
                self.calls[phase] += 1

        return timed


def option_pair(text: str) -> tuple[str, Any]:
    """``key=value`` with a JSON value (``warm_start=true``, ``max_iter=1000``)."""
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def _metrics(run_dir: Path) -> list[dict[str, Any]]:
    lines = (run_dir / "metrics.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines if line.strip()]


def full_run(config: LearnConfig, run_dir: Path) -> dict[str, Any]:
    """Run ``config`` in ``run_dir``; the figures as a JSON-ready dict."""
    timer = Timer()
    start = time.perf_counter()
    parts = build(config, Registry.discover(), run_dir)
    run = Run(config, run_dir, parts)
    learner = parts.learner
    learner.retrain = timer.wrap("training", learner.retrain)  # type: ignore[method-assign]
    run._episode = timer.wrap("exploration", run._episode)  # type: ignore[method-assign]
    run._settle = timer.wrap("evaluation", run._settle)  # type: ignore[method-assign]
    run._evaluate = timer.wrap("evaluation", run._evaluate)  # type: ignore[method-assign]
    run.start()
    run.explore()
    parts.domain.close()
    wall = time.perf_counter() - start
    last = run.last_eval
    return {
        "domain": config.domain,
        "approach": config.approach,
        "seed": config.seed,
        "transitions": run.progress.transitions,
        "episodes": run.progress.episode,
        "query_cost": run.progress.query_cost,
        "solved": last.get("solved"),
        "tasks": last.get("tasks"),
        "wall_s": round(wall, 2),
        "seconds": {k: round(v, 2) for k, v in timer.seconds.items()}
        | {"other": round(wall - sum(timer.seconds.values()), 2)},
        "calls": timer.calls,
        "eval_compute_s": round(sum(line["eval_s"] for line in _metrics(run_dir)), 2),
        "fits_reused": {
            "classifiers": [learner.classifier_cache.hits, learner.classifier_cache.misses],
            "samplers": {
                "reused": learner.sampler_memory.hits,
                "warm": learner.sampler_memory.warm,
                "fresh": learner.sampler_memory.fresh,
            },
        },
        # CPU seconds of this process and of the forked evaluations it waited for: what the
        # run cost whatever else shared the cores (wall_s depends on that)
        "cpu_s": round(_cpu(resource.RUSAGE_SELF), 2),
        "eval_children_cpu_s": round(_cpu(resource.RUSAGE_CHILDREN), 2),
        # ru_maxrss is in KiB on Linux
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "load_average": [round(x, 2) for x in os.getloadavg()],
    }


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", default="pickplace1d")
    parser.add_argument("--approach", default="main")
    parser.add_argument("--transitions", type=int, default=1000)
    parser.add_argument("--tasks", type=int, default=50, help="evaluation tasks")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--classifier-option",
        type=option_pair,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a classifier hyperparameter (LearnConfig.classifier_options), repeatable",
    )
    parser.add_argument(
        "--set",
        type=option_pair,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="any other LearnConfig key (eval_every=2, sampler_warm_iterations=0), repeatable",
    )
    parser.add_argument("--out", type=Path, help="keep the run directory here")
    parser.add_argument(
        "--smoke", action="store_true", help="tiny budget and models, for the CI smoke test"
    )
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    options: dict[str, Any] = dict(args.classifier_option)
    overrides: dict[str, Any] = {}
    if args.smoke:
        options = {"n_members": 2, "max_iter": 50, **options}
        overrides = {
            "transitions": 4,
            "eval_tasks": 2,
            "demos": 5,
            "sampler_iterations": 20,
            "max_trajs": 5,
            "timeout": 2.0,
        }
    config = LearnConfig.from_mapping(
        {
            "domain": args.domain,
            "approach": args.approach,
            "seed": args.seed,
            "transitions": args.transitions,
            "eval_tasks": args.tasks,
            "classifier_options": options,
            **overrides,
            **dict(args.set),
        }
    )
    if args.out is not None:
        figures = full_run(config, args.out)
    else:
        with tempfile.TemporaryDirectory(prefix="apl-full-run-") as tmp:
            figures = full_run(config, Path(tmp))
    json.dump(figures, sys.stdout)
    sys.stdout.write("\n")
    return figures


if __name__ == "__main__":
    main()
