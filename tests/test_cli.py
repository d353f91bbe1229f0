"""The ``apl`` command: its output contract and its one-line errors."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from unified_planning.environment import get_environment
from unified_planning.io import PDDLReader

APL = [sys.executable, "-m", "apl.cli.main"]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*APL, *args], capture_output=True, text=True, timeout=300)


def test_plan_json_reports_the_summary_and_writes_pddl(tmp_path: Path) -> None:
    result = run(
        "plan",
        "--domain",
        "pickplace1d",
        "--oracle",
        "--tasks",
        "10",
        "--json",
        "--out",
        str(tmp_path),
    )
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    for key in (
        "domain",
        "planner",
        "tasks",
        "solved",
        "planning_failures",
        "execution_failures",
        "median_task_s",
    ):
        assert key in report
    assert report["tasks"] == 10 and report["solved"] >= 9
    problems = sorted((tmp_path / "problems").glob("*.pddl"))
    assert len(problems) == 10
    get_environment().credits_stream = None
    get_environment().error_used_name = False
    domain = (tmp_path / "domain.pddl").read_text()
    assert PDDLReader().parse_problem_string(domain, problems[0].read_text())


def test_pddl_prints_the_reference_domain() -> None:
    result = run("pddl", "--domain", "pickplace1d", "--oracle")
    assert result.returncode == 0
    assert "(:action Pick" in result.stdout and "; controller: PickPlace()" in result.stdout


def test_plugins_lists_the_builtin_planners() -> None:
    result = run("plugins")
    assert result.returncode == 0
    for name in ("pyperplan", "fast-downward", "symk", "command", "pickplace1d"):
        assert name in result.stdout
    assert "BROKEN" not in result.stdout


def _one_line_error(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode != 0
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


def test_unknown_planner_names_the_choices() -> None:
    line = _one_line_error(run("plan", "--oracle", "--planner", "nope"))
    assert "unknown planner 'nope'" in line and "pyperplan" in line and "symk" in line


def test_unknown_domain_names_the_choices() -> None:
    line = _one_line_error(run("plan", "--oracle", "--domain", "nope"))
    assert "unknown domain 'nope'" in line and "pickplace1d" in line


def test_unknown_option_is_one_line() -> None:
    line = _one_line_error(run("plan", "--oracle", "--frobnicate"))
    assert "frobnicate" in line


def test_command_planner_without_template_is_refused() -> None:
    line = _one_line_error(run("plan", "--oracle", "--planner", "command"))
    assert "--planner-command" in line


def test_render_writes_a_picture_and_an_animation(tmp_path: Path) -> None:
    from PIL import Image

    png, gif = tmp_path / "s.png", tmp_path / "d.gif"
    result = run(
        "render", "--domain", "pickplace1d", "--task", "2", "--out", str(png), "--video", str(gif)
    )
    assert result.returncode == 0, result.stderr
    with Image.open(png) as image:
        assert image.size[0] > 100 and image.size[1] > 100
    with Image.open(gif) as anim:
        assert getattr(anim, "n_frames", 1) >= 2  # a GIF's frames


def test_render_needs_an_output() -> None:
    line = _one_line_error(run("render", "--domain", "pickplace1d"))
    assert "--out" in line
