"""The authors' settings as config options (docs/deviations.md, items 4 and 6b-6d): each
does what its name says, its default is the paper's loop, and a run with them on resumes
to the run that was not stopped."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import apl
from apl.abstraction import abstract, all_ground_atoms
from apl.config import ConfigError, LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.two_rooms import TwoRooms
from apl.expert import OracleExpert
from apl.explore.explorers import Lookahead, random_action
from apl.learning.interpretation import binary_entropy
from apl.learning.models import Models
from apl.loop import Run, build, read_config
from apl.registry import Registry
from apl.structs import Task
from tests.test_loop import metrics, small

#: the new keys with the value that takes the authors' side
AUTHORS: dict[str, Any] = {
    "episode_end": "plan",
    "explore_tasks": 3,
    "repeated_objects": True,
    "lookahead_atoms": "true",
    "retrain_every": 3,
}


def _run(config: LearnConfig, run_dir: Path) -> Run:
    registry = Registry.discover(use_env=False)
    return Run(config, run_dir, build(config, registry, run_dir))


def _episode_steps(run_dir: Path) -> list[int]:
    """Transitions per episode, from the query cost curve of a run evaluated only at its
    end (its last line's points, then the last line itself)."""
    last = metrics(run_dir)[-1]
    ends = [t for t, _ in last.get("query_cost_between", [])] + [last["transitions"]]
    return list(np.diff([0, *ends]))


def test_the_defaults_are_the_paper_s_loop_and_an_older_config_reads_with_them(
    tmp_path: Path,
) -> None:
    """A config without the keys is today's loop and names no departure; a run folder
    whose config.json an older build wrote, without them, reads with the defaults."""
    config = LearnConfig()
    assert (config.episode_end, config.explore_tasks, config.repeated_objects) == (
        "horizon", 0, False,
    )  # fmt: skip
    assert (config.lookahead_atoms, config.retrain_every) == ("all", 1)
    assert config.departures() == []
    older = {k: v for k, v in small().to_json().items() if k not in AUTHORS}
    (tmp_path / "config.json").write_text(json.dumps(older))
    assert read_config(tmp_path) == small()
    assert LearnConfig(**AUTHORS).departures() == [
        ("episode end", "plan"),
        ("explore tasks", "3"),
        ("repeated objects", "true"),
        ("lookahead atoms", "true"),
        ("retrain every", "3"),
    ]
    assert {k: LearnConfig(**AUTHORS).to_json()[k] for k in AUTHORS} == AUTHORS


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("episode_end", "first", "unknown episode_end 'first'; choose one of horizon, plan"),
        ("lookahead_atoms", "false", "unknown lookahead_atoms 'false'; choose one of all, true"),
        ("explore_tasks", -1, "explore_tasks must be >= 0, got -1"),
        ("explore_tasks", 5000, "explore_tasks must be at most 1,000, got 5,000"),
        ("retrain_every", 0, "retrain_every must be >= 1, got 0"),
        ("repeated_objects", 1, "repeated_objects must be true or false, got 1"),
    ],
)
def test_a_bad_value_is_refused_in_one_line(key: str, value: Any, message: str) -> None:
    with pytest.raises(ConfigError) as err:
        LearnConfig.from_mapping({key: value}, source="x.toml")
    assert str(err.value) == f"x.toml: {message}"


def test_an_episode_ends_with_the_explorer_s_first_plan(tmp_path: Path) -> None:
    """With ``episode_end = "plan"`` no lookahead episode is longer than ``max_horizon``
    transitions, and the default episode cap is the budget over it; by default episodes
    run to PickPlace1D's horizon of 3."""
    apl.learn(small(eval_every=1000).to_json(), out=tmp_path / "horizon")
    apl.learn(small(eval_every=1000, episode_end="plan").to_json(), out=tmp_path / "plan")
    assert _episode_steps(tmp_path / "horizon") == [3, 3]
    plan = _episode_steps(tmp_path / "plan")
    assert max(plan) <= 2 and len(plan) == 3  # the cap: 6 / max_horizon episodes
    one = small(episode_end="plan", max_horizon=1, transitions=5, eval_every=1000)
    apl.learn(one.to_json(), out=tmp_path / "one")
    assert _episode_steps(tmp_path / "one") == [1] * 5


@pytest.mark.parametrize("one_plan", [False, True])
def test_a_planning_explorer_stops_after_its_first_plan(one_plan: bool) -> None:
    """With ``one_plan`` the explorer gives its first plan's actions, then None (the
    episode ends); without, it plans again. An empty plan gives one random action."""
    domain = PickPlace1D()
    state = domain.sample_tasks("explore", 1, 0)[0].init
    rng = np.random.default_rng(0)
    plans = [[random_action(domain.controllers, state, rng) for _ in range(2)], []]
    explorer = Lookahead(domain.controllers, domain.simulate, one_plan=one_plan)
    explorer.plan = lambda *args: plans.pop(0) if plans else []  # type: ignore[method-assign]
    explorer.start(state, object(), rng)  # type: ignore[arg-type]
    taken = [explorer.next_action(state, rng) for _ in range(4)]
    if one_plan:
        assert all(taken[:2]) and taken[2:] == [None, None]
    else:
        assert all(a is not None for a in taken)  # the empty second plan: a random action
    explorer.plan = lambda *args: []  # type: ignore[method-assign]
    explorer.start(state, object(), rng)  # type: ignore[arg-type]
    first = explorer.next_action(state, rng)
    assert first is not None and (explorer.next_action(state, rng) is None) == one_plan


def test_episodes_start_from_a_fixed_pool_of_exploration_tasks(tmp_path: Path) -> None:
    """``explore_tasks = N``: the pool holds the exploration stream's first N tasks, each
    episode starts from one of them, drawn with replacement, and the default draws a new
    task per episode."""
    config = small(transitions=15, explore_tasks=2, eval_every=1000, episode_end="plan")
    run = _run(config, tmp_path / "pool")
    starts: list[Task] = []
    draw = run._next_task

    def recorded() -> Task:
        starts.append(draw())
        return starts[-1]

    run._next_task = recorded  # type: ignore[method-assign]
    run.start()
    run.explore()
    stream = run.parts.domain.sample_tasks("explore", 3, config.seed)
    pool = run._explore_pool
    assert len(pool) == 2 and not pool[0].init.allclose(pool[1].init)
    assert all(p.init.allclose(s.init) for p, s in zip(pool, stream, strict=False))
    assert len(starts) == run.progress.episode > 2
    assert all(any(s is p for p in pool) for s in starts)
    assert {id(s) for s in starts} == {id(p) for p in pool}


def test_repeated_object_atoms_are_asked_and_answered_false(tmp_path: Path) -> None:
    """With ``repeated_objects`` the atoms of a Two Rooms state are 23, not 20: ``On(b,
    b)`` for each of its 3 blocks. The expert answers those false; abstraction and
    operators keep to distinct objects; an Ask All episode asks them, and a resumed run
    reads them back from the checkpoint."""
    domain = TwoRooms()
    try:
        state = domain.sample_tasks("explore", 1, 0)[0].init
        distinct = all_ground_atoms(domain.predicates, state.objects)
        atoms = all_ground_atoms(domain.predicates, state.objects, repeated=True)
        repeated = [a for a in atoms if len(set(a.objects)) < len(a.objects)]
        assert (len(distinct), len(atoms)) == (20, 23)
        assert {a.predicate.name for a in repeated} == {"On"}
        assert set(distinct) <= set(atoms)
        answers = OracleExpert(domain.expert_interpretation()).answer(state, repeated)
        assert [label for _, label in answers] == [False] * 3
        assert abstract(state, domain.predicates, domain.expert_interpretation()) <= set(distinct)
    finally:
        domain.close()
    config = LearnConfig(
        domain="two_rooms", approach="ask-all", transitions=2, max_episodes=1, eval_tasks=1,
        demos=2, classifier_options={"max_iter": 50, "n_members": 3}, sampler_iterations=20,
        sampler_restarts=1, max_trajs=3, repeated_objects=True, background_eval=False,
        timeout=1.0, max_samples=20,
    )  # fmt: skip
    apl.learn(config, out=tmp_path / "run")
    assert metrics(tmp_path / "run")[-1]["query_cost"] == 3 * 23  # 3 states of 23 atoms
    run = _run(config, tmp_path / "run")
    run.load()
    dataset = run.parts.learner.dataset
    asked = [ex for ex in dataset if len(set(ex.atom.objects)) < len(ex.atom.objects)]
    assert [ex.atom.predicate.name for ex in asked] == ["On"] * 9
    assert not any(ex.label for ex in asked)
    run.parts.domain.close()


def test_true_scoring_ignores_the_atoms_classified_false() -> None:
    """``lookahead_atoms = "true"`` sums the entropy of the atoms whose probability
    exceeds 0.5 only; "all" of every atom."""
    proba = np.array([0.9, 0.2, 0.6, 0.45])
    entropy = binary_entropy(proba)
    scored = Lookahead((), lambda s, a: s, true_only=True)._score(proba)
    assert scored == pytest.approx(entropy[0] + entropy[2])
    assert Lookahead((), lambda s, a: s)._score(proba) == pytest.approx(entropy.sum())


def test_retraining_every_n_episodes_retrains_n_times_fewer(tmp_path: Path) -> None:
    """``retrain_every = 3`` retrains after episodes 3, 6, ... and after the last; the
    evaluations between use the models of the last retraining."""
    counts = {every: _retrained_after(tmp_path / f"every-{every}", every) for every in (1, 3)}
    assert counts[1] == [1, 2, 3, 4, 5, 6, 7]
    assert counts[3] == [3, 6, 7]  # episode 7 is the last


def _retrained_after(run_dir: Path, every: int) -> list[int]:
    """The episodes after which a 7-episode run with ``retrain_every`` retrains."""
    run = _run(small(transitions=21, retrain_every=every, eval_every=2), run_dir)
    run.start()
    retrain = run.parts.learner.retrain
    calls: list[int] = []

    def counted() -> Models:
        calls.append(run.progress.episode)
        return retrain()

    run.parts.learner.retrain = counted  # type: ignore[method-assign]
    run.explore()
    return calls


def test_a_run_with_the_authors_settings_resumes_to_the_uninterrupted_run(
    tmp_path: Path,
) -> None:
    """Every generator and the pool are what the stopped run had, and the models are
    rebuilt from a checkpoint written at a retraining: stopped after an episode that did
    not retrain, or after one that did, the resumed run writes the same metrics."""
    config = small(transitions=16, eval_every=2, **AUTHORS).to_json()
    apl.learn(config, out=tmp_path / "whole")
    whole = metrics(tmp_path / "whole")
    assert len(whole) >= 3

    class Stop(Exception):
        pass

    for episode in (2, 3):

        def stop(summary: dict[str, Any], episode: int = episode) -> None:
            if summary["episode"] == episode:
                raise Stop

        out = tmp_path / f"stopped-{episode}"
        with pytest.raises(Stop):
            apl.learn(config, out=out, on_progress=stop)
        apl.learn(out=out, resume=True)
        assert metrics(out) == whole, episode
