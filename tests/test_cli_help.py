"""A command line that explains itself: choices and defaults in ``--help``,
``-h``, ``--version``, shell completion, ``learn``'s planning options, and third-party
output silenced unless ``--verbose``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from reliability_support import apl, apl_here

#: wide enough that no help line is wrapped
WIDE = {"COLUMNS": "400", "TERMINAL_WIDTH": "400"}
COMMANDS = ("learn", "plan", "pddl", "render", "plugins", "report", "sweep", "results")


def test_help_lists_the_choices_from_the_registry_and_the_config() -> None:
    text = apl_here("learn", "-h", env=WIDE).stdout
    for shown in (
        "main, glib, random-actions, no-actions, ask-all, ask-none, ask-randomly, no-explore",
        "glib, hybrid, lookahead, none, random,",  # --explorer
        "all, bald, entropy, none, random,",  # --query-policy
        "oracle, human",  # --expert
        "ensemble, forest, mlp, sklearn:NAME, expert:NAME, module:Class",  # --classifier
        "portfolio, pyperplan, symk, up:NAME",  # --planner
        "blocks, pickplace1d, two_rooms",  # --domain
        "or a drop-in plugin's name",
        "--timeout", "--n-abstract", "--n-samples", "--max-samples",
    ):  # fmt: skip
        assert shown in text, shown
    assert "portfolio, pyperplan, symk, up:NAME" in apl_here("plan", "-h", env=WIDE).stdout


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_states_defaults_one_way(command: str) -> None:
    result = apl_here(command, "--help", env=WIDE)
    assert result.returncode == 0 and "Usage: apl" in result.stdout
    assert "(default:" not in result.stdout  # no default in prose
    if command in ("learn", "plan", "sweep"):
        assert "[default: pickplace1d]" in result.stdout or "[default: 1000]" in result.stdout


def test_short_help_and_version() -> None:
    assert apl_here("-h").stdout == apl_here("--help").stdout
    assert "Usage: apl plan" in apl_here("plan", "-h").stdout
    version = apl_here("--version")
    assert version.returncode == 0 and version.stdout.startswith("apl 0.")


def _complete(*words: str) -> list[str]:
    env = {"_APL_COMPLETE": "complete_bash", "COMP_WORDS": " ".join(["apl", *words]),
           "COMP_CWORD": str(len(words))}  # fmt: skip
    result = apl_here(env=env)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_the_shell_completes_the_choices() -> None:
    assert _complete("learn", "--approach", "ask-") == ["ask-all", "ask-none", "ask-randomly"]
    assert _complete("learn", "--query-policy", "") == ["all", "bald", "entropy", "none", "random"]
    assert "two_rooms" in _complete("plan", "--domain", "t")
    plugins = Path(__file__).parents[1] / "examples" / "plugins"
    assert _complete("learn", "--plugins", str(plugins), "--classifier", "k") == ["knn"]


def test_learn_takes_the_planning_options(tmp_path: Path) -> None:
    small = "demos = 3\nsampler_iterations = 20\ntimeout = 9.0\nn_samples = 7\n"
    (tmp_path / "small.toml").write_text(small)
    result = apl_here(
        "learn", "--config", tmp_path / "small.toml", "--approach", "no-explore",
        "--classifier", "expert:pickplace1d",
        "--transitions", "0", "--tasks", "1", "--timeout", "3", "--n-abstract", "4",
        "--max-samples", "300", "--out", tmp_path / "run", "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert (config["timeout"], config["n_abstract"], config["max_samples"]) == (3.0, 4, 300)
    assert (config["n_samples"], config["demos"]) == (7, 3)  # the file's, where not given
    resumed = apl_here("learn", "--resume", tmp_path / "run", "--json")  # no option was given
    assert resumed.returncode == 0, resumed.stderr


def test_banners_and_warnings_only_with_verbose() -> None:
    """PyBullet's banner (Blocks renders with PyBullet) and unified-planning's warnings
    (``up:pyperplan`` warns of names and timeouts) are silenced unless --verbose."""
    args = ("plan", "--oracle", "--domain", "blocks", "--tasks", "1", "--planner", "up:pyperplan")
    quiet = apl(*args, "--json")
    assert quiet.returncode == 0 and quiet.stderr == "", quiet.stderr
    assert json.loads(quiet.stdout)["solved"] == 1
    verbose = apl("--verbose", *args, "--json")
    assert "pybullet build time" in verbose.stderr and "UserWarning" in verbose.stderr
