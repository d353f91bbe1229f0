"""Every package folder is listed in pyproject.toml, so a built wheel holds all of apl."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_is_listed() -> None:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    found = set()
    for top, name in config["package-dir"].items():
        for init in (ROOT / name).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / name)
            found.add(".".join([top, *rel.parts]))
    assert found <= listed, f"add to pyproject.toml packages: {sorted(found - listed)}"


def test_ci_runs_the_readme_test_command_then_the_slow_tier() -> None:
    """README's test command is CI's first step; the slow tier, CI's second, is not empty."""
    readme = (ROOT / "README.md").read_text()
    command = readme.split("Set up and run the tests:", 1)[1].split("```bash\n", 1)[1]
    command = command.split("\n", 1)[0]
    steps = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if "pytest" in line]
    assert len(steps) == 2 and steps[0].startswith(command + " ")
    assert "pytest -m slow" in steps[1]
    marked = sum(p.read_text().count("mark.slow") for p in (ROOT / "tests").glob("test_*.py"))
    assert marked >= 3, "no test is in the slow tier"
