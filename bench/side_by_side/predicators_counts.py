"""Run the authors' `interactive_learning` main approach and count its queries.

The predicators project logs only the total query cost per cycle. This runner imports
their code (a checkout given by ``--predicators``, run in its own virtual environment),
wraps three functions of their ``predicators.main`` module and their teacher, and writes
one JSON line per online-learning cycle to ``--out``:

* ``Teacher.answer_query``: each ground atom asked is counted under its predicate's name;
  the query cost is the atom count, as their ``GroundAtomsHoldQuery.cost`` has it.
* ``_generate_interaction_results``: marks a cycle's end and its transitions.
* ``_run_testing`` / ``_save_test_results``: evaluation runs only at the cycles where the
  transitions reach a value of ``--eval-at`` (and at the last cycle; before the first
  cycle only with ``--eval-offline``); other cycles skip it, which changes no learning
  (it only shifts the seeds their planner draws at evaluation).

A fourth wrap is for speed only: their MLP training writes the best weights so far to a
temporary file with ``torch.save`` at every improving iteration (nearly every one) and
reads them back at the end; ``--memory-checkpoints`` (on by default) keeps that copy in
memory instead, which gives the same weights and cuts a fit's time by two to four here.

Every other setting is the paper's runs' (their ``scripts/configs/interactive_learning.yaml``,
``main`` on ``cover``), except the caps given on the command line. Run it with their
venv's Python; it sets ``PYTHONHASHSEED=0`` (their ``main`` asserts it) by re-executing
itself when needed.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

#: The paper's `main` approach on PickPlace1D (their ``cover`` entry), as command flags.
PAPER_FLAGS: dict[str, str] = {
    "env": "cover_handempty",
    "approach": "interactive_learning",
    "excluded_predicates": "Covers,Holding,HandEmpty",
    "max_num_steps_interaction_request": "3",
    "explorer": "greedy_lookahead",
    "predicate_mlp_classifier_n_reinitialize_tries": "5",
    "predicate_mlp_classifier_init": "normal",
    "num_online_learning_cycles": "100",
    "online_learning_max_transitions": "1000",
    "min_data_for_nsrt": "10",
    "sampler_disable_classifier": "True",
    "mlp_classifier_balance_data": "False",
    "sesame_use_necessary_atoms": "False",
}


def _parse() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--predicators", type=Path, required=True, help="their checkout")
    parser.add_argument("--seed", type=int, required=True)
    parser.add_argument("--transitions", type=int, default=1000)
    parser.add_argument("--mlp-max-itr", type=int, default=100_000)
    parser.add_argument(
        "--eval-at",
        default="",
        help="comma-separated transition counts to evaluate at (the last cycle always is)",
    )
    parser.add_argument(
        "--eval-offline", action="store_true", help="evaluate before the first cycle too"
    )
    parser.add_argument(
        "--memory-checkpoints",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="keep their best-weights checkpoint in memory rather than in a temporary file",
    )
    parser.add_argument("--out", type=Path, required=True, help="run folder")
    parser.add_argument(
        "extra", nargs="*", help="more of their flags, as NAME=VALUE, overriding the paper's"
    )
    return parser.parse_args()


class Counts:
    """Running totals of one run: atoms asked per predicate, cost, transitions."""

    def __init__(self, path: Path, eval_at: list[int], transitions: int) -> None:
        self.path = path
        self.per_predicate: Counter[str] = Counter()
        self.cost = 0.0
        self.transitions = 0
        self.cycle: int | None = None
        self.eval_at = sorted(eval_at)
        self.budget = transitions
        self.start = time.perf_counter()
        self.evaluate_now = False  # set before the first cycle by main()
        self.eval_s = 0.0
        self.explore_s = 0.0

    def due(self, before: int) -> bool:
        """Whether the cycle that took transitions from ``before`` to now evaluates."""
        if self.transitions >= self.budget:
            return True
        return any(before < t <= self.transitions for t in self.eval_at)

    def write(self, solved: float | None, their_cost: float | None) -> None:
        """Append one cycle's line to the JSONL file."""
        row: dict[str, Any] = {
            "cycle": self.cycle,
            "transitions": self.transitions,
            "query_cost": self.cost,
            "their_query_cost": their_cost,
            "queries_per_predicate": dict(sorted(self.per_predicate.items())),
            "solved": solved,
            "eval_s": round(self.eval_s, 1),
            "explore_s": round(self.explore_s, 1),
            "elapsed_s": round(time.perf_counter() - self.start, 1),
        }
        with self.path.open("a") as f:
            f.write(json.dumps(row) + "\n")


def _memory_checkpoints() -> None:
    """Make their ``ml_models`` save and load its best-weights checkpoint in memory."""
    from predicators import ml_models

    store: dict[str, dict[str, Any]] = {}
    torch = ml_models.torch

    class _Torch:
        """Their module's ``torch``, with ``save``/``load`` of a state dict by file name."""

        def __getattr__(self, name: str) -> Any:
            return getattr(torch, name)

        @staticmethod
        def save(state: dict[str, Any], name: str) -> None:
            store[name] = {k: v.detach().clone() for k, v in state.items()}

        @staticmethod
        def load(name: str) -> dict[str, Any]:
            return store.pop(name)

    ml_models.torch = _Torch()


def _install(counts: Counts) -> Any:
    """Wrap their teacher and main loop's helpers; return their ``main`` module."""
    from predicators import main as pmain
    from predicators import teacher
    from predicators.structs import GroundAtomsHoldQuery

    answer = teacher.Teacher.answer_query

    def counted_answer(self: Any, state: Any, query: Any) -> Any:
        if isinstance(query, GroundAtomsHoldQuery):
            for atom in query.ground_atoms:
                counts.per_predicate[atom.predicate.name] += 1
            counts.cost += query.cost
        return answer(self, state, query)

    teacher.Teacher.answer_query = counted_answer

    generate = pmain._generate_interaction_results

    def counted_generate(env: Any, teach: Any, requests: Any, cycle_num: Any = None) -> Any:
        start = time.perf_counter()
        results, cost = generate(env, teach, requests, cycle_num)
        counts.explore_s = time.perf_counter() - start
        before = counts.transitions
        counts.transitions += sum(len(r.actions) for r in results)
        counts.cycle = cycle_num
        counts.evaluate_now = counts.due(before)
        return results, cost

    pmain._generate_interaction_results = counted_generate

    run_testing = pmain._run_testing

    def sparse_testing(env: Any, approach: Any) -> Any:
        if not counts.evaluate_now:
            counts.eval_s = 0.0
            return {"skipped": True}
        start = time.perf_counter()
        metrics = run_testing(env, approach)
        counts.eval_s = time.perf_counter() - start
        return metrics

    pmain._run_testing = sparse_testing

    save = pmain._save_test_results

    def counted_save(results: Any, online_learning_cycle: Any) -> None:
        their_cost = results.get("query_cost")
        if results.get("skipped"):
            counts.write(None, their_cost)
            return
        counts.write(results["num_solved"], their_cost)
        save(results, online_learning_cycle)

    pmain._save_test_results = counted_save
    return pmain


def main() -> None:
    """Parse, set up their config through argv, and run their pipeline with counting."""
    if os.environ.get("PYTHONHASHSEED") != "0":
        os.environ["PYTHONHASHSEED"] = "0"
        os.execv(sys.executable, [sys.executable, *sys.argv])
    args = _parse()
    out: Path = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    flags = dict(PAPER_FLAGS)
    flags["online_learning_max_transitions"] = str(args.transitions)
    flags["predicate_mlp_classifier_max_itr"] = str(args.mlp_max_itr)
    for item in args.extra:
        name, _, value = item.partition("=")
        flags[name] = value
    for name in ("results_dir", "approach_dir", "eval_trajectories_dir", "data_dir"):
        flags[name] = str(out / name)
    flags["log_file"] = str(out / "log.txt")
    flags["seed"] = str(args.seed)
    (out / "flags.json").write_text(json.dumps(flags, indent=1) + "\n")
    metrics = out / "cycles.jsonl"
    metrics.unlink(missing_ok=True)
    eval_at = [int(t) for t in args.eval_at.split(",") if t]
    counts = Counts(metrics, eval_at, args.transitions)
    counts.evaluate_now = args.eval_offline
    sys.path.insert(0, str(args.predicators.resolve()))
    os.chdir(args.predicators.resolve())  # their code finds its assets relative to here
    pmain = _install(counts)
    if args.memory_checkpoints:
        _memory_checkpoints()
    sys.argv = ["predicators/main.py"] + [x for k, v in flags.items() for x in (f"--{k}", v)]
    pmain.main()


if __name__ == "__main__":
    main()
