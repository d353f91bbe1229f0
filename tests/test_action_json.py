"""Saved actions load back: :meth:`apl.structs.Action.from_json` reads the steps of
``apl plan --out``'s actions/taskNNN.json, and replayed through the Gymnasium environment
they end every task as ``apl plan`` reported (solved, or not)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from reliability_support import apl_here

import apl.gym
from apl.domains.blocks import Blocks
from apl.evaluation import action_json
from apl.structs import Action

TASKS = 4


@pytest.mark.parametrize("name", ["pickplace1d", "blocks"])
def test_saved_actions_replay_through_the_environment_to_the_same_outcome(
    name: str, tmp_path: Path
) -> None:
    out = tmp_path / name
    args = ("--domain", name, "--tasks", str(TASKS), "--seed", "3", "--out", out)
    done = apl_here("plan", "--oracle", *args)
    assert done.returncode == 0, done.stderr
    outcomes = json.loads((out / "results.json").read_text())["outcomes"]
    env = apl.gym.make(name)
    unwrapped = env.unwrapped
    assert isinstance(unwrapped, apl.gym.DomainEnv)
    replayed = 0
    for k, outcome in enumerate(outcomes):
        env.reset(seed=3 if k == 0 else None)  # task k of the stream apl plan --seed 3 planned
        assert unwrapped.task is not None
        saved = out / "actions" / f"task{k:03d}.json"
        if not saved.exists():  # a planning failure saves no actions
            assert outcome["failure"] == "planning"
            continue
        steps = json.loads(saved.read_text())
        actions = [
            Action.from_json(s, unwrapped.domain.controllers, unwrapped.task.objects) for s in steps
        ]
        assert [action_json(a) for a in actions] == steps == outcome["actions"]
        state, terminated = unwrapped.task.init, False
        for action in actions:
            _, _, terminated, _, info = env.step(unwrapped.encode(action))
            assert "invalid_action" not in info
            state = unwrapped.domain.simulate(state, action)
        assert terminated == outcome["solved"]
        assert unwrapped.state is not None and unwrapped.state.allclose(state, atol=1e-9)
        replayed += 1
    env.close()
    assert replayed >= TASKS - 1


def test_from_json_refuses_what_is_not_a_saved_action() -> None:
    domain = Blocks()
    task = domain.sample_tasks("test", 1, 0)[0]
    demo = domain.demonstrate(task)
    step = action_json(demo[0])
    assert Action.from_json(step, domain.controllers, task.objects) == demo[0]
    cases = [
        ([], "an action is an object with controller, objects and params"),
        ({"controller": "Pick", "objects": []}, "has no params"),
        ({**step, "controller": "Fly"}, "action controller 'Fly' is not one of Pick,"),
        ({**step, "objects": ["robot", "b99"]}, "the task has no object 'b99'"),
        ({**step, "objects": "robot"}, "objects and params must be lists"),
        ({**step, "params": ["x"]}, "params must be numbers"),
        ({**step, "objects": step["objects"][:1]}, "takes 2 object(s), got 1"),
    ]
    for data, message in cases:
        with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
            Action.from_json(data, domain.controllers, task.objects)
    place = next(a for a in demo if a.params)
    too_far = {**action_json(place), "params": [1e9] * len(place.params)}
    with pytest.raises(ValueError, match="is outside"):
        Action.from_json(too_far, domain.controllers, task.objects)
