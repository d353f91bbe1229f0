"""apl from Python, used as a notebook would: ``apl.learn``, ``apl.load_run`` and
``apl.make``'s Gymnasium environments."""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import apl
from apl.cli.plan import oracle_planner
from apl.planning.bilevel import BilevelConfig
from apl.registry import Registry
from tests.reliability_support import fast_toml

#: check_env's warnings that an unbounded feature Box earns (object features have no bounds)
_UNBOUNDED = ("minimum value is -infinity", "maximum value is infinity")


def test_import_apl_loads_no_heavy_module() -> None:
    code = "import apl, sys; print(sorted({'torch', 'gymnasium', 'pybullet'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_learn_then_load_the_run_and_plan_with_its_models(tmp_path: Path) -> None:
    out = tmp_path / "run"
    seen: list[dict[str, Any]] = []
    summary = apl.learn(
        fast_toml(tmp_path), out=out, transitions=6, eval_tasks=2, on_progress=seen.append
    )
    assert summary["done"] and summary["transitions"] == 6 and summary["tasks"] == 2
    assert [s["transitions"] for s in seen] == [3, 6]
    assert (out / "learned" / "domain.pddl").exists()
    with pytest.raises(ValueError, match="give no config"):
        apl.learn(out=out, resume=True, transitions=9)
    assert apl.learn(out=out, resume=True) == summary  # a finished run has nothing left to do

    with apl.load_run(out) as run:
        assert run.config.transitions == 6 and run.domain.name == "pickplace1d"
        assert run.metrics[-1]["transitions"] == 6
        assert set(run.classifiers) == {p.name for p in run.domain.predicates}
        assert all(hasattr(c, "predict_proba") for c in run.classifiers.values())
        assert run.operators and "(:action" in run.pddl
        task = run.test_tasks(1)[0]
        assert {a.predicate for a in run.abstract(task.init)} <= set(run.domain.predicates)
        result = run.plan(task)
        assert result.solved or result.reason
        assert all(a.controller in run.domain.controllers for a in result.actions)
        summary_now = run.evaluate(2)
        assert summary_now.tasks == 2
        assert len(summary_now.outcomes) == 2


@pytest.mark.parametrize("domain", ["pickplace1d", "two_rooms", "blocks"])
def test_each_domain_environment_passes_gymnasiums_checker(domain: str) -> None:
    env = apl.make(domain)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, apl.DomainEnv)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(unwrapped)  # renders through render_mode="rgb_array" too
        other = [str(w.message) for w in caught if not any(u in str(w.message) for u in _UNBOUNDED)]
        assert other == []
        obs, info = env.reset(seed=3)
        assert obs.shape == (len(unwrapped.observation_names),)
        assert info["goal"]
    finally:
        env.close()


def test_the_reference_plan_stepped_through_the_environment_earns_reward_one() -> None:
    env = apl.make("pickplace1d", render_mode="rgb_array")
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, apl.DomainEnv)
    obs, _ = env.reset(seed=0)
    task = unwrapped.task
    assert task is not None
    (first,) = unwrapped.domain.sample_tasks("test", 1, 0)  # reset(seed=s): apl's stream s
    assert task.goal == first.goal and task.init.allclose(first.init)
    goal_bits = [n for n, x in zip(unwrapped.observation_names, obs, strict=True) if x == 1.0]
    assert {n.removeprefix("goal ") for n in goal_bits if n.startswith("goal")}
    pyperplan = Registry.discover(use_env=False).create("planners", "pyperplan")
    plan = oracle_planner(unwrapped.domain, pyperplan, BilevelConfig()).plan(
        task, np.random.default_rng(0)
    )
    assert plan.solved and plan.actions
    rewards, ends = [], []
    for action in plan.actions:
        obs, reward, terminated, truncated, info = env.step(unwrapped.encode(action))
        assert info["action"] == repr(action)
        rewards.append(reward)
        ends.append((terminated, truncated))
    assert rewards == [0.0] * (len(rewards) - 1) + [1.0]
    assert ends[-1] == (True, False) and not any(t for t, _ in ends[:-1])
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.ndim == 3 and frame.dtype == np.uint8
    env.close()


def test_an_episode_is_truncated_at_the_evaluation_horizon() -> None:
    env = apl.make("pickplace1d")
    env.reset(seed=1)
    nowhere = {"controller": 0, "params": np.array([-1.0])}  # x = 0: no block, no target
    steps = 0
    truncated = terminated = False
    while not (truncated or terminated):
        _, reward, terminated, truncated, _ = env.step(nowhere)
        steps += 1
    assert (steps, reward, terminated) == (100, 0.0, False)
    env.close()


def test_an_action_on_the_wrong_objects_does_nothing_and_says_why() -> None:
    env = apl.make("blocks")
    obs, _ = env.reset(seed=0)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, apl.DomainEnv)
    robot = unwrapped.slot_names.index("robot0")
    pick = [c.name for c in unwrapped.domain.controllers].index("Pick")
    action = {"controller": pick, "objects": np.array([robot, robot]), "params": np.zeros(2)}
    after, reward, _, _, info = env.step(action)
    assert "invalid_action" in info and reward == 0.0
    assert np.array_equal(obs, after)
    env.close()
