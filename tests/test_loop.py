"""The active learning loop: the expert is reached only through queries, runs are
reproducible, and the approaches do what their names say."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from types import FrameType
from typing import Any, ClassVar

import pytest

from apl.config import LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.learner import WorldView
from apl.loop import Run, build
from apl.registry import Registry

FAST = {"max_iter": 200}


def small(**changes: Any) -> LearnConfig:
    base: dict[str, Any] = dict(
        transitions=6,
        eval_tasks=3,
        demos=10,
        classifier_options=FAST,
        sampler_iterations=100,
        max_trajs=10,
    )
    base.update(changes)
    return LearnConfig(**base)


def run_to_end(config: LearnConfig, run_dir: Path, registry: Registry | None = None) -> Run:
    reg = registry or Registry.discover(use_env=False)
    run = Run(config, run_dir, build(config, reg, run_dir))
    run.start()
    run.explore()
    return run


def metrics(run_dir: Path) -> list[dict[str, Any]]:
    rows = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    for row in rows:
        row.pop("eval_s")
        row.pop("elapsed_s")
    return rows


#: where the expert's interpretation may be asked, as (module, function) of the nearest
#: caller outside the interpretation's plumbing: the expert answering a query, the expert's
#: initial examples, the evaluator judging an executed plan, and the run directory's
#: snapshot of the expert's truth for the report's figure
EXPERT_CALLERS = frozenset(
    {
        ("apl/expert.py", "answer"),
        ("apl/expert.py", "initial_examples"),
        ("apl/evaluation.py", "judge"),
        ("apl/snapshots.py", "_expert"),
    }
)
#: modules that only pass a classifier's call through (batching, abstraction)
PLUMBING = ("apl/abstraction.py", "domains/pickplace1d/expert.py")


def _caller() -> tuple[str, str]:
    """The nearest function outside the plumbing that led to this call, as (module, name)."""
    frame: FrameType | None = sys._getframe(2)  # the watched classifier's caller
    while frame is not None:
        path = Path(frame.f_code.co_filename).as_posix()
        if not path.endswith(PLUMBING):
            module = next((m for m, _ in EXPERT_CALLERS if path.endswith(m)), path)
            return module, frame.f_code.co_name
        frame = frame.f_back
    return "", ""


class _WatchedPickPlace(PickPlace1D):
    """PickPlace1D whose expert interpretations record who asked them."""

    callers: ClassVar[list[tuple[str, str]]] = []

    def expert_interpretation(self):  # type: ignore[no-untyped-def]
        inner = super().expert_interpretation()

        def watch(classify):  # type: ignore[no-untyped-def]
            def classify_and_record(state, groundings):  # type: ignore[no-untyped-def]
                self.callers.append(_caller())
                return classify(state, groundings)

            return classify_and_record

        return {pred: watch(c) for pred, c in inner.items()}


def test_the_learner_sees_the_expert_only_through_answers(tmp_path: Path) -> None:
    assert {f for f in WorldView.__dataclass_fields__} == {
        "name",
        "types",
        "predicates",
        "controllers",
        "simulate",
        "deterministic",  # whether simulate draws randomness: nothing of the expert's
    }
    registry = Registry.discover(use_env=False)
    registry.entries["domains"]["watched"] = _WatchedPickPlace
    _WatchedPickPlace.callers.clear()
    # evaluation in this process, so that its calls are watched too (a forked child's are not)
    config = small(domain="watched", transitions=3, background_eval=False)
    run = run_to_end(config, tmp_path / "run", registry)
    callers = set(_WatchedPickPlace.callers)
    assert callers <= EXPERT_CALLERS, callers - EXPERT_CALLERS
    assert {("apl/expert.py", "answer"), ("apl/expert.py", "initial_examples")} <= callers
    assert ("apl/evaluation.py", "judge") in callers
    assert not hasattr(run.parts.learner, "expert")


@pytest.mark.parametrize("workers", [1, 3])
def test_evaluating_in_forked_children_changes_no_result(tmp_path: Path, workers: int) -> None:
    """Background evaluation (forked children beside the next episode, each judging the
    next task left) writes the metrics, checkpoint and learned files an in-process
    evaluation writes, but for the seconds."""
    runs = {}
    for background in (True, False):
        out = tmp_path / f"background-{background}"
        config = small(background_eval=background, eval_workers=workers, eval_tasks=5)
        runs[background] = run_to_end(config, out)
    assert metrics(tmp_path / "background-True") == metrics(tmp_path / "background-False")
    assert len(metrics(tmp_path / "background-True")) == runs[True].progress.metrics_lines
    for name in ("learned/domain.pddl",):
        assert (tmp_path / "background-True" / name).read_text() == (
            tmp_path / "background-False" / name
        ).read_text()


def test_the_same_config_and_seed_give_the_same_metrics(tmp_path: Path) -> None:
    run_to_end(small(seed=3), tmp_path / "a")
    run_to_end(small(seed=3), tmp_path / "b")
    assert metrics(tmp_path / "a") == metrics(tmp_path / "b")
    assert len(metrics(tmp_path / "a")) >= 3
    assert (tmp_path / "a" / "learned" / "domain.pddl").read_text() == (
        tmp_path / "b" / "learned" / "domain.pddl"
    ).read_text()


def test_no_actions_only_queries_initial_states(tmp_path: Path) -> None:
    run = run_to_end(small(approach="no-actions", max_episodes=3), tmp_path / "run")
    assert run.progress.transitions == 0
    assert run.progress.episode == 3
    demo_states = {id(s) for t in run.parts.learner.transitions for s in (t.state, t.next_state)}
    queried = [ex.state for ex in run.parts.learner.dataset if id(ex.state) not in demo_states]
    assert queried, "no-actions with the entropy policy still asks about initial states"
    starts = PickPlace1D().sample_tasks("explore", 3, seed=0)
    assert all(any(s.allclose(t.init) for t in starts) for s in queried)


@pytest.mark.parametrize(
    ("approach", "expect_queries"),
    [("ask-none", False), ("ask-all", True)],
)
def test_query_policies_ask_what_their_names_say(
    tmp_path: Path, approach: str, expect_queries: bool
) -> None:
    run = run_to_end(small(approach=approach), tmp_path / "run")
    per_state = 7  # PickPlace1D: 4 Covers + 2 Holding + 1 HandEmpty ground atoms
    if expect_queries:
        assert run.progress.query_cost >= per_state * run.progress.transitions
    else:
        assert run.progress.query_cost == 0


def test_every_approach_runs_and_random_actions_act(tmp_path: Path) -> None:
    domain = PickPlace1D()
    for approach in ("glib", "random-actions", "ask-randomly"):
        run = run_to_end(small(approach=approach, transitions=3), tmp_path / approach)
        assert run.progress.transitions == 3, approach
        explored = run.parts.learner.transitions[-3:]
        for t in explored:  # the steps taken are the environment's own transitions
            assert t.next_state.allclose(domain.simulate(t.state, t.action)), approach
        counts = run.progress.queries_per_predicate
        assert sum(counts.values()) == run.progress.query_cost <= 7 * 4, approach


def test_the_query_cost_curve_has_every_episode_and_survives_a_resume(tmp_path: Path) -> None:
    """Evaluating every 3rd episode, each metrics line carries the (transitions, query
    cost) of the episodes since the line before, so the report's curve steps once per
    episode; a run stopped between two evaluations and resumed writes the same lines."""
    import apl
    from apl.report.runs import load_run

    config = small(transitions=15, eval_every=3).to_json()
    seen: list[tuple[int, int]] = []
    apl.learn(config, out=tmp_path / "whole",
              on_progress=lambda s: seen.append((s["transitions"], s["query_cost"])))  # fmt: skip
    lines = metrics(tmp_path / "whole")
    assert len(seen) >= 4 and len(lines) < len(seen)  # some episodes were not evaluated
    assert any("query_cost_between" in line for line in lines)
    whole = load_run(tmp_path / "whole")
    assert whole is not None
    xs, ys = whole.series("query_cost")
    points = [(int(x), int(y)) for x, y in zip(xs, ys, strict=True)]
    assert points == [(0, lines[0]["query_cost"]), *seen]

    class Stop(Exception):
        pass

    def stop_after_episode_4(summary: dict[str, Any]) -> None:
        if summary["episode"] == 4:  # between the evaluations after episodes 3 and 6
            raise Stop

    with pytest.raises(Stop):
        apl.learn(config, out=tmp_path / "stopped", on_progress=stop_after_episode_4)
    apl.learn(out=tmp_path / "stopped", resume=True)
    assert metrics(tmp_path / "stopped") == lines
