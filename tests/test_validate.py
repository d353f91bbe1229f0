"""``apl validate --domain D --problem P --plan PLAN``: unified-planning's validator on
any plan, the plans ``apl plan --out`` saves among them, with the step that fails and why
in one line (exit code 1), and "valid" otherwise; files that cannot be read or parsed are
one ``apl: error:`` line (exit code 2)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from reliability_support import apl_here, one_line_error

from apl.pddl.validate import validate


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``apl plan --oracle --out`` of four Blocks tasks: every plan found, with its PDDL."""
    out = tmp_path_factory.mktemp("plans") / "blocks"
    done = apl_here("plan", "--oracle", "--domain", "blocks", "--tasks", "4", "--out", out)
    assert done.returncode == 0, done.stderr
    return out


def files(planned: Path, task: str, plan: Path | None = None) -> list[str | Path]:
    """The ``--domain``, ``--problem`` and ``--plan`` options for ``task``'s files."""
    return ["--domain", planned / "domain.pddl", "--problem", planned / "problems" / f"{task}.pddl",
            "--plan", plan or planned / "plans" / f"{task}.plan"]  # fmt: skip


def steps(planned: Path, task: str = "task000") -> list[str]:
    return (planned / "plans" / f"{task}.plan").read_text().splitlines()


def verdict(*args: str | Path) -> tuple[int, str]:
    """The exit code and the one line ``apl validate`` prints."""
    done = apl_here("validate", *args)
    lines = done.stdout.splitlines()
    assert len(lines) == 1 and not done.stderr, (done.stdout, done.stderr)
    return done.returncode, lines[0]


def test_every_saved_plan_is_valid(planned: Path) -> None:
    tasks = sorted(p.stem for p in (planned / "plans").glob("*.plan"))
    assert len(tasks) == 4
    for task in tasks:
        n = len(steps(planned, task))
        assert verdict(*files(planned, task)) == (0, f"valid: {n} steps reach the goal of {task}")


def test_a_plan_with_a_step_removed_fails_at_the_next_step_that_needs_it(
    planned: Path, tmp_path: Path
) -> None:
    plan = steps(planned)
    first = next(i for i, s in enumerate(plan) if s.startswith(("(Pick ", "(Unstack ")))
    block = plan[first].strip("()").split()[2]
    needs = next(i for i in range(first + 1, len(plan)) if f" {block}" in plan[i])
    broken = tmp_path / "broken.plan"
    broken.write_text("".join(f"{s}\n" for i, s in enumerate(plan) if i != first))
    code, line = verdict(*files(planned, "task000", broken))
    assert code == 1
    # the step that used the held block is now one earlier, and its holding is false
    assert line.startswith(f"invalid: step {needs}, {plan[needs]}: precondition")
    assert f"(Holding robot {block})" in line and line.endswith(("is false", "are false"))


def test_a_plan_cut_short_names_the_goal_atoms_it_misses(planned: Path, tmp_path: Path) -> None:
    plan = steps(planned)
    short = tmp_path / "short.plan"
    short.write_text("\n".join(plan[:-1]) + "\n")
    last = plan[-1].strip("()").split()  # (Stack robot b3 b0): On(b3, b0) is missing
    assert verdict(*files(planned, "task000", short)) == (
        1,
        f"invalid: {len(plan) - 1} steps apply but do not reach the goal: "
        f"goal (On {last[2]} {last[3]}) is false",
    )
    empty = tmp_path / "empty.plan"
    empty.write_text("; nothing to do\n")
    code, line = verdict(*files(planned, "task000", empty))
    assert code == 1 and line.startswith("invalid: the plan has no steps: it does not reach")


@pytest.mark.parametrize(
    ("step", "reason"),
    [
        ("(Fly robot b0)", "the domain has no action Fly"),
        ("(Pick robot b9)", "the problem has no object b9"),
        ("(Pick robot)", "Pick takes 2 arguments, got 1"),
        ("(Pick b0 robot)", "argument 1, b0, is a block, not a robot"),
        ("Pick robot b0", "not a step (action arg ...)"),
    ],
)
def test_a_step_the_files_do_not_allow_is_named_with_its_line(
    planned: Path, tmp_path: Path, step: str, reason: str
) -> None:
    plan = tmp_path / "odd.plan"
    first = steps(planned)[0]
    plan.write_text(f"; cost = 9 (unit cost)\n\n{first}\n{step}\n")
    assert verdict(*files(planned, "task000", plan)) == (
        1,
        f"invalid: step 2 (line 4), {step}: {reason}",
    )


def test_files_that_cannot_be_read_or_parsed_are_one_line(planned: Path, tmp_path: Path) -> None:
    problem = planned / "problems" / "task000.pddl"
    plan = planned / "plans" / "task000.plan"
    missing = tmp_path / "missing.pddl"
    line = one_line_error(apl_here("validate", "--domain", missing, "--problem", problem,
                                   "--plan", plan))  # fmt: skip
    assert line == f"apl: error: {missing}: cannot read: No such file or directory"
    line = one_line_error(apl_here("validate", "--domain", problem, "--problem", problem,
                                   "--plan", plan))  # fmt: skip
    assert re.fullmatch(rf"apl: error: {re.escape(str(problem))}:1: .*'domain'.*", line)
    broken = tmp_path / "broken.pddl"
    broken.write_text(problem.read_text().replace("(:init", "(:init (Holding robot"))
    line = one_line_error(apl_here("validate", *files(planned, "task000")[:2], "--problem",
                                   broken, "--plan", plan))  # fmt: skip
    assert line.startswith(f"apl: error: {broken}:")
    assert "Missing option '--plan'" in one_line_error(
        apl_here("validate", "--domain", problem, "--problem", problem)
    )


def test_the_library_gives_the_same_verdict(planned: Path) -> None:
    found = validate(
        planned / "domain.pddl",
        planned / "problems" / "task001.pddl",
        planned / "plans" / "task001.plan",
    )
    assert found.valid and found.message.startswith("valid: ")
