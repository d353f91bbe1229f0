"""Refit a run's predicate classifiers from its checkpoint, with other options if asked.

Run: ``python bench/refit.py RUN [--option KEY=VALUE ...] [--labels N]``, where RUN is a
run folder (``apl learn --out RUN``, or a sweep's ``OUT/DOMAIN/APPROACH/seedS``). For each predicate
it prints the labels the run had gathered, the share labelled true, the members the
fitted classifier kept with their training losses (for plugins that record them), and
the fit's wall seconds; its last line holds the same figures as JSON.

The fits are the run's own: its classifier plugin, its options from ``config.json``
(``--option`` values override them; a value is read as JSON, as bench/full_run.py reads
it, so ``fail_gap=-Infinity``) and each predicate's seed, on the checkpoint's labelled
atoms, so the figures are those of the run's last retraining before its checkpoint.
With ``--labels N`` they are those of the retraining that had N labelled atoms (the
learner's log line "retrained: N labelled atoms"): the checkpoint keeps the atoms in the
order they arrived, and the fits are deterministic, so an earlier fit can be replayed to
see, for example, which predicate's members a logged warning was about.
It shows what a classifier option does to the fits of a real run, without running one:
the ensemble's ``fail_gap`` was measured this way on a noisy-expert run
(docs/architecture.md, "A member has failed when ...").

A benchmark, not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path
from typing import Any

import numpy as np
from full_run import option_pair

from apl import checkpoint
from apl.learning.classifier import classifier_factory
from apl.learning.dataset import AtomDataset, derived_seed, new_classifier
from apl.registry import Registry
from apl.rundir import RunDir


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("run", type=Path)
    parser.add_argument(
        "--option", action="append", default=[], type=option_pair, metavar="KEY=VALUE"
    )
    parser.add_argument("--labels", type=int, help="refit on the first N labelled atoms")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(message)s")
    run = RunDir(args.run)
    config = json.loads(run.config.read_text())
    options = {**config["classifier_options"], **dict(args.option)}
    registry = Registry.discover()
    domain = registry.create("domains", config["domain"])
    dataset = checkpoint.load(run.checkpoint, domain).dataset
    if args.labels is not None:
        if not 0 < args.labels <= len(dataset):
            parser.error(f"--labels must be in 1..{len(dataset)} (the checkpoint's labels)")
        dataset = AtomDataset(dataset.examples[: args.labels])
    factory = classifier_factory(registry, config["classifier"], **options)
    print(f"{args.run}: classifier {config['classifier']}, options {options}")
    figures: dict[str, dict[str, Any]] = {}
    for pred in dataset.predicates():
        X, y = dataset.xy(pred)
        start = time.perf_counter()
        fitted = new_classifier(factory, derived_seed(config["seed"], pred.name), pred.types)
        fitted.fit(X, y)
        wall = time.perf_counter() - start
        plugin = getattr(fitted.plugin, "plugin", fitted.plugin)  # under RelationalScaling
        losses = getattr(plugin, "train_loss_", None)
        kept = "" if losses is None else f", {len(losses)} members, losses {np.round(losses, 3)}"
        print(f"{pred.name}: {len(y)} labels, {y.mean():.3f} true{kept}, {wall:.1f} s")
        figures[pred.name] = {
            "labels": len(y),
            "true": float(y.mean()),
            "losses": None if losses is None else [float(v) for v in losses],
            "wall_s": round(wall, 3),
        }
    print(json.dumps({"options": options, "labels": len(dataset), "predicates": figures}))


if __name__ == "__main__":
    main()
