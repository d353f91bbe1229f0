"""The hybrid explorer: GLIB's plan to a babbled goal first, then lookahead from
the state that plan reached, then a new goal; lookahead at once when no goal plan is
found; random actions when neither plans; and ``apl learn --explorer hybrid`` runs.

The models are the conformance checks' (PickPlace1D's reference operators and fixture
ensembles voting over expert labels, so entropies vary as a learner's do); the GLIB and
lookahead inside are the real ones, wrapped only to record what each planned, and where.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from reliability_support import apl_here, fast_toml, metrics

from apl.explore.explorers import Glib, Hybrid, Lookahead, hybrid, random_action
from apl.learner import WorldView
from apl.learning.models import Models
from apl.loop import explorer_context
from apl.plugins.planners.pyperplan_planner import PyperplanPlanner
from apl.structs import Action, State
from apl.testing import check_explorer
from apl.testing.exploration import CONFIG, _world

WORLD = _world()
DOMAIN = WORLD.domain
CONTEXT = explorer_context(CONFIG, WorldView.of(DOMAIN), PyperplanPlanner())
#: every plan asked for: (which explorer, the state it planned from, the plan)
Calls = list[tuple[str, State, list[Action]]]


class RecordingGlib(Glib):
    def __init__(self, calls: Calls, n_goals: int) -> None:
        super().__init__(CONTEXT.controllers, CONTEXT.make_planner, n_goals)
        self.calls = calls

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        actions = super().plan(state, models, rng)
        self.calls.append(("glib", state, list(actions)))
        return actions


class RecordingLookahead(Lookahead):
    def __init__(self, calls: Calls) -> None:
        super().__init__(CONTEXT.controllers, CONTEXT.simulate, CONFIG.max_trajs, 2)
        self.calls = calls

    def plan(self, state: State, models: Models, rng: np.random.Generator) -> list[Action]:
        actions = super().plan(state, models, rng)
        self.calls.append(("lookahead", state, list(actions)))
        return actions


def recording(calls: Calls, n_goals: int = CONFIG.glib_goals) -> Hybrid:
    return Hybrid(CONTEXT.controllers, RecordingGlib(calls, n_goals), RecordingLookahead(calls))


def run(
    models: Models, steps: int, seed: int, n_goals: int = CONFIG.glib_goals
) -> tuple[list[Action | None], list[State], Calls]:
    """The actions a recording hybrid takes from the start of the checks' second task
    (hand empty: every babbled goal is reachable with these models), and the states it
    took them in, each action simulated."""
    calls: Calls = []
    explorer = recording(calls, n_goals)
    rng = np.random.default_rng(seed)
    state = WORLD.tasks[1].init
    explorer.start(state, models, rng)
    actions: list[Action | None] = []
    states = []
    for _ in range(steps):
        states.append(state)
        action = explorer.next_action(state, rng)
        actions.append(action)
        assert action is not None
        state = DOMAIN.simulate(state, action)
    return actions, states, calls


def test_hybrid_passes_check_explorer() -> None:
    check_explorer(hybrid)


def test_the_factory_builds_glib_and_lookahead_from_the_config() -> None:
    built = hybrid(context=CONTEXT)
    assert built.glib.n_goals == CONFIG.glib_goals
    assert (built.lookahead.max_trajs, built.lookahead.max_horizon) == (
        CONFIG.max_trajs,
        CONFIG.max_horizon,
    )


def test_a_goal_plan_is_followed_then_lookahead_plans_from_where_it_led() -> None:
    actions, states, calls = run(WORLD.models, steps=8, seed=0)
    which = [name for name, _, _ in calls]
    assert which[:2] == ["glib", "lookahead"], which
    assert all(plan for _, _, plan in calls), "every plan here should have actions"
    # the plans alternate, each from the state the previous one's last action reached
    assert which == ["glib", "lookahead"] * (len(calls) // 2) + ["glib"] * (len(calls) % 2)
    step = 0
    for _, planned_from, plan in calls:
        assert states[step].allclose(planned_from) and planned_from is states[step]
        assert actions[step : step + len(plan)] == plan[: len(actions) - step]
        step += len(plan)
    assert step >= len(actions)
    # the goal plan led somewhere else: lookahead does not plan from the start again
    assert not calls[1][1].allclose(calls[0][1])


def test_each_episode_begins_with_a_goal() -> None:
    """An episode cut short while a goal plan was followed: the next starts with GLIB again
    (a resumed run rebuilds its explorer, so nothing may carry over)."""
    calls: Calls = []
    explorer = recording(calls)
    rng = np.random.default_rng(0)
    state = WORLD.tasks[1].init
    for _ in range(2):
        explorer.start(state, WORLD.models, rng)
        explorer.next_action(state, rng)
    assert [(name, bool(plan)) for name, _, plan in calls] == [("glib", True)] * 2


def test_lookahead_plans_at_once_when_no_goal_plan_is_found() -> None:
    actions, states, calls = run(WORLD.models, steps=3, seed=0, n_goals=0)
    assert [(name, bool(plan)) for name, _, plan in calls[:2]] == [
        ("glib", False),
        ("lookahead", True),
    ]
    assert calls[1][1] is states[0]  # from the same state, no action spent in between
    assert actions[: len(calls[1][2])] == calls[1][2][:3]


def test_random_actions_when_no_operators_exist() -> None:
    actions, states, calls = run(WORLD.bare, steps=4, seed=3)
    # each step tries both, finds nothing, and draws the action as random_action does
    assert [name for name, _, _ in calls] == ["glib", "lookahead"] * 4
    assert all(plan == [] for _, _, plan in calls)
    rng = np.random.default_rng(3)
    assert actions == [random_action(CONTEXT.controllers, s, rng) for s in states]
    assert len({a.params for a in actions if a is not None}) == 4


def test_apl_learn_explores_with_hybrid_and_writes_metrics(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = apl_here(
        "learn", "--explorer", "hybrid", "--config", fast_toml(tmp_path),
        "--transitions", "6", "--tasks", "2", "--eval-every", "3", "--out", out, "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert json.loads((out / "config.json").read_text())["explorer"] == "hybrid"
    rows = metrics(out)
    # evaluated before exploring and after the last episode; the explorer's actions were
    # taken (6 transitions) and their states queried
    assert [row["transitions"] for row in rows] == [0, 6]
    assert rows[-1]["query_cost"] > 0 and all(0 <= row["solved"] <= 2 for row in rows)
