"""Plans a user can see: ``apl plan --out`` writes each plan found, in a
file a validator reads, and its continuous actions; ``--json`` gives each task's outcome
and reason (log.txt names the step of a sketch that did not refine); ``apl pddl --run``
prints a run's learned domain; ``apl render --run`` animates the learned models' plan for
a task, or, for a task they do not solve, the deepest partial refinement."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from PIL import Image
from reliability_support import apl_here, one_line_error

from apl.testing.planners import validate_plan

#: a run whose models solve tasks in seconds: expert predicates (``expert:pickplace1d``),
#: operators and samplers learned from ten demonstrations, no exploration
EXPERT_RUN = """\
demos = 10
sampler_iterations = 300
min_operator_data = 2
timeout = 2.0
"""


def _learn(folder: Path, config: str) -> Path:
    """The run ``config`` makes in ``folder``/run, with the expert's predicates and no
    exploration, evaluated on two tasks."""
    (folder / "run.toml").write_text(config)
    result = apl_here(
        "learn", "--config", folder / "run.toml", "--approach", "no-explore",
        "--classifier", "expert:pickplace1d", "--transitions", "0", "--tasks", "2",
        "--out", folder / "run", "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    return folder / "run"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _learn(tmp_path_factory.mktemp("expert_run"), EXPERT_RUN)


def _validates(out: Path, index: int) -> bool:
    name = f"task{index:03d}"
    return validate_plan(
        (out / "domain.pddl").read_text(),
        (out / "problems" / f"{name}.pddl").read_text(),
        (out / "plans" / f"{name}.plan").read_text().splitlines(),
    )


def test_plan_out_writes_plans_a_validator_accepts(tmp_path: Path) -> None:
    result = apl_here(
        "plan", "--oracle", "--domain", "blocks", "--tasks", "2", "--out", tmp_path, "--json"
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["solved"] == 2 and len(report["outcomes"]) == 2
    for outcome in report["outcomes"]:
        i = outcome["index"]
        assert _validates(tmp_path, i)
        assert (
            outcome["plan"]
            == (tmp_path / "plans" / f"task{i:03d}.plan").read_text().split("\n")[:-1]
        )
        actions = json.loads((tmp_path / "actions" / f"task{i:03d}.json").read_text())
        assert len(actions) == len(outcome["plan"]) == outcome["n_actions"] > 0
        assert {"controller", "objects", "params"} == set(actions[0])
    assert json.loads((tmp_path / "results.json").read_text())["outcomes"] == report["outcomes"]


def test_plan_json_gives_each_failure_its_reason(tmp_path: Path) -> None:
    result = apl_here(
        "plan", "--oracle", "--tasks", "2", "--max-samples", "1", "--out", tmp_path, "--json"
    )
    assert result.returncode == 0, result.stderr
    failed = [o for o in json.loads(result.stdout)["outcomes"] if o["failure"]]
    assert failed, "one refinement sample should not solve every PickPlace1D task"
    for outcome in failed:
        assert outcome["failure"] == "planning" and "refinement samples used" in outcome["reason"]
        assert not (tmp_path / "plans" / f"task{outcome['index']:03d}.plan").exists()


def test_plan_run_writes_the_learned_plans(run_dir: Path, tmp_path: Path) -> None:
    result = apl_here("plan", "--run", run_dir, "--tasks", "2", "--out", tmp_path, "--json")
    assert result.returncode == 0, result.stderr
    solved = [o["index"] for o in json.loads(result.stdout)["outcomes"] if o["solved"]]
    assert solved
    for i in solved:
        assert _validates(tmp_path, i)


def test_pddl_run_prints_the_learned_domain(run_dir: Path) -> None:
    result = apl_here("pddl", "--run", run_dir)
    assert result.returncode == 0, result.stderr
    assert result.stdout == (run_dir / "learned" / "domain.pddl").read_text()
    assert "(:action" in result.stdout


def test_pddl_needs_one_source() -> None:
    assert "exactly one of --oracle" in one_line_error(apl_here("pddl"))


def test_render_run_animates_the_learned_plan(run_dir: Path, tmp_path: Path) -> None:
    gif = tmp_path / "plan.gif"
    result = apl_here("render", "--run", run_dir, "--task", "1", "--video", gif)
    assert result.returncode == 0, result.stderr
    planned = apl_here("plan", "--run", run_dir, "--tasks", "2", "--json")
    plan = json.loads(planned.stdout)["outcomes"][1]["plan"]
    with Image.open(gif) as animation:
        assert getattr(animation, "n_frames", 1) == len(plan) + 1  # a GIF's frames
        width, height = animation.size
        caption = animation.convert("L").crop((0, 240, width, height))  # under the 240-px frame
        darkest = caption.getextrema()[0]  # an "L" image's extrema: (min, max)
        assert height > 240 and isinstance(darkest, int) and darkest < 100  # dark text, white band


def test_log_txt_names_the_step_that_failed(tmp_path: Path) -> None:
    """With one refinement sample a task, the run's evaluation fails; log.txt says at
    which step of which sketch."""
    run = _learn(tmp_path, EXPERT_RUN + "max_samples = 1\n")
    log = (run / "log.txt").read_text()
    assert re.search(r"planning failure: could not refine .*: step \d+ of \d+, \w+\(", log), log


def test_render_run_draws_the_partial_refinement_of_a_failed_task(
    run_dir: Path, tmp_path: Path
) -> None:
    """With one refinement sample the models solve no task; the PNG and GIF are written
    all the same (exit 0), the GIF one frame per refined step, after a line saying the
    task was not solved at which step."""
    png, gif = tmp_path / "failed.png", tmp_path / "failed.gif"
    result = apl_here(
        "render", "--run", run_dir, "--task", "1", "--max-samples", "1", "--out", png,
        "--video", gif,
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    note = result.stdout.splitlines()[0]
    assert note.startswith("test task 1 not solved: could not refine ") and " of " in note
    with Image.open(png) as image:
        assert image.size[1] > 240  # a caption band under the 240-px frame
    with Image.open(gif) as animation:
        assert 1 <= getattr(animation, "n_frames", 1) <= len(note.split(") ")) + 1
