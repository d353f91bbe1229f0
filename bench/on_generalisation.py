"""How well Blocks' learned predicates generalise from 3-4-block to 5-6-block states.

Run: ``python bench/on_generalisation.py [--run DIR] [--label-all N] [--variants ...]``.

Training data, one of:

* ``--run DIR``: the labelled atoms of a run's checkpoint (``DIR/checkpoint.json``), e.g.
  of ``apl learn --domain blocks --approach ask-all --transitions 100 --tasks 5
  --eval-every 100 --out DIR``: the labels exactly as that run's learner had them;
* ``--label-all N`` (default 50, used when ``--run`` is not given): the expert's label of
  every ground atom in every state of the scripted demonstrations of the first N demo
  tasks (3-4 blocks), what a learner would have after asking about everything.

Evaluation states: the initial states of the first ``--eval-tasks`` test tasks (5-6
blocks, seed ``--seed``) and every state the demonstrator passes through on them. Every
ground atom of every predicate there is classified by the fitted classifier and by the
expert.

A variant is ``CLASSIFIER[+rel][,key=value...]``: the registered classifier plugin, with
``+rel`` the relational input columns as a run has them (for each pair of arguments of
one type, the first one's features minus the second's,
:func:`apl.learning.features.relational_features`, min-max scaled,
:func:`apl.learning.dataset.new_classifier`), without it the plain concatenation; and
hyperparameters as plugin options (numbers parsed as such, ``none`` as None). For
instance ``ensemble``, ``ensemble+rel``, ``ensemble+rel,min_scale=0``, ``forest+rel``.

Prints one JSON object per variant (a line each): per predicate the errors, the false
positives and negatives, the atoms, the evaluation states with at least one
wrong atom, balanced accuracy, and the fit's seconds. A benchmark,
not a test: it asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from apl.abstraction import groundings
from apl.checkpoint import load
from apl.domains.blocks import Blocks
from apl.learner import demonstrated_states
from apl.learning.classifier import classifier_factory
from apl.learning.dataset import AtomDataset, derived_seed, new_classifier
from apl.learning.features import relational_features
from apl.registry import Registry
from apl.structs import Object, Predicate, State


def label_all(domain: Blocks, states: list[State]) -> AtomDataset:
    """The expert's label of every ground atom of every predicate in ``states``."""
    expert = domain.expert_interpretation()
    data = AtomDataset()
    for state in states:
        for pred in domain.predicates:
            combos = groundings(pred, state.objects)
            if not combos:
                continue
            for objs, label in zip(combos, expert[pred](state, combos), strict=True):
                data.add(state, pred(*objs), bool(label))
    return data


def rows(
    pred: Predicate, state: State, combos: list[tuple[Object, ...]], relational: bool
) -> np.ndarray:
    X = np.stack([state.vec(objs) for objs in combos])
    return relational_features(X, pred.types) if relational else X


def parse_variant(text: str) -> tuple[str, bool, dict[str, Any]]:
    head, *opts = text.split(",")
    name, relational = (head[: -len("+rel")], True) if head.endswith("+rel") else (head, False)
    options: dict[str, Any] = {}
    for opt in opts:
        key, value = opt.split("=", 1)
        if value.lower() == "none":
            options[key] = None
        else:
            try:
                options[key] = int(value)
            except ValueError:
                try:
                    options[key] = float(value)
                except ValueError:
                    options[key] = value
    return name, relational, options


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", type=Path, help="a run directory whose checkpoint to use")
    parser.add_argument("--label-all", type=int, default=50, help="demo tasks to label fully")
    parser.add_argument("--eval-tasks", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--predicates", nargs="*", default=None, help="default: all")
    parser.add_argument("--variants", nargs="+", default=["ensemble", "ensemble+rel"])
    args = parser.parse_args(argv)

    domain = Blocks()
    if args.run is not None:
        data = load(args.run / "checkpoint.json", domain).dataset
        source = f"run {args.run}"
    else:
        data = label_all(domain, demonstrated_states(domain, "demo", args.label_all, args.seed))
        source = f"expert labels of every atom of {args.label_all} demonstrations"
    eval_states = demonstrated_states(domain, "test", args.eval_tasks, args.seed)
    expert = domain.expert_interpretation()
    predicates = [
        p for p in data.predicates() if args.predicates is None or p.name in set(args.predicates)
    ]
    registry = Registry.discover(use_env=False)
    for variant in args.variants:
        name, relational, options = parse_variant(variant)
        factory = classifier_factory(registry, name, **options)
        result: dict[str, Any] = {
            "variant": variant,
            "train": source,
            "eval_states": len(eval_states),
            "predicates": {},
        }
        for pred in predicates:
            X, y = data.xy(pred)
            X = X[:, : sum(t.dim for t in pred.types)]  # the plain columns, whatever xy adds
            if relational:
                X = relational_features(X, pred.types)
            start = time.perf_counter()
            s = derived_seed(args.seed, pred.name)
            clf = (new_classifier(factory, s, pred.types) if relational else factory(s)).fit(X, y)
            fit_s = time.perf_counter() - start
            tp = tn = fp = fn = bad = 0
            for state in eval_states:
                combos = groundings(pred, state.objects)
                if not combos:
                    continue
                truth = np.asarray(expert[pred](state, combos), dtype=bool)
                proba = np.asarray(clf.predict_proba(rows(pred, state, combos, relational)))
                guess = proba[:, 1] > 0.5
                tp += int((guess & truth).sum())
                tn += int((~guess & ~truth).sum())
                fp += int((guess & ~truth).sum())
                fn += int((~guess & truth).sum())
                bad += int((guess != truth).any())
            tpr = tp / (tp + fn) if tp + fn else 1.0
            tnr = tn / (tn + fp) if tn + fp else 1.0
            result["predicates"][pred.name] = {
                "train_rows": len(y),
                "train_true": int(y.sum()),
                "atoms": tp + tn + fp + fn,
                "errors": fp + fn,
                "false_pos": fp,
                "false_neg": fn,
                "states_wrong": bad,
                "balanced_accuracy": round((tpr + tnr) / 2, 4),
                "fit_s": round(fit_s, 2),
            }
        print(json.dumps(result), flush=True)
    domain.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
