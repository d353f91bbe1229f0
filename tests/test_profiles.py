"""The ``authors`` profile: a preset under the keys a config gives, recorded in the run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from apl.cli.main import app
from apl.config import ConfigError, LearnConfig
from apl.results import cell_name
from apl.sweep import expand


def test_the_authors_profile_takes_the_authors_side_of_every_option() -> None:
    config = LearnConfig.from_mapping({"profile": "authors", "domain": "blocks"})
    assert math.isclose(config.alpha, 0.05 * math.log(2))
    assert (config.episode_end, config.explore_tasks, config.retrain_every) == ("plan", 50, 10)
    assert config.repeated_objects and config.lookahead_atoms == "true"
    assert config.classifier_options["bootstrap"] is False
    assert config.classifier_options["relational"] is False
    assert config.classifier_options["solver"] == "adam"
    assert config.domain_options == {"robot_pose": "fixed"}
    assert (config.sampler_restarts, config.sampler_warm_iterations) == (1, 0)


def test_each_domain_gets_its_own_domain_options() -> None:
    two_rooms = LearnConfig.from_mapping({"profile": "authors", "domain": "two_rooms"})
    pickplace = LearnConfig.from_mapping({"profile": "authors", "domain": "pickplace1d"})
    assert two_rooms.domain_options == {"controllers": "authors"}
    assert pickplace.domain_options == {}


def test_a_key_given_beside_the_profile_wins_and_tables_merge_key_by_key() -> None:
    config = LearnConfig.from_mapping(
        {
            "profile": "authors",
            "domain": "two_rooms",
            "retrain_every": 1,
            "classifier_options": {"max_iter": 2000},
            "domain_options": {"dial": "moving"},
        }
    )
    assert config.retrain_every == 1
    assert config.classifier_options["max_iter"] == 2000
    assert config.classifier_options["bootstrap"] is False  # the profile's, kept
    assert config.domain_options == {"controllers": "authors", "dial": "moving"}


def test_a_profile_run_reads_back_as_it_was_made_and_has_a_cell_of_its_own() -> None:
    config = LearnConfig.from_mapping({"profile": "authors", "domain": "blocks", "seed": 3})
    assert LearnConfig.from_mapping(json.loads(json.dumps(config.to_json()))) == config
    assert config.departures() == [("profile", "authors")]
    assert cell_name(config) == "main-profile-authors"
    assert cell_name(LearnConfig()) == "main"


def test_an_unknown_profile_is_refused_with_the_choices() -> None:
    with pytest.raises(ConfigError, match="unknown profile 'author'; choose one of authors"):
        LearnConfig.from_mapping({"profile": "author"})


def test_a_sweep_lays_the_profile_under_each_cell(tmp_path: Path) -> None:
    cells = expand(["blocks", "two_rooms"], ["main"], [0], {"profile": "authors"}, tmp_path)
    assert [c.config.domain_options for c in cells] == [
        {"robot_pose": "fixed"},
        {"controllers": "authors"},
    ]


def test_apl_learn_puts_the_config_file_over_the_profile(tmp_path: Path) -> None:
    """--profile is the bottom layer: the file's keys and the flags go over it."""
    config = tmp_path / "small.toml"
    config.write_text(
        "demos = 3\nalpha = 0.05\n[classifier_options]\nmax_iter = 30\nn_members = 2\n"
    )
    out = tmp_path / "run"
    argv = ["learn", "--profile", "authors", "--config", str(config), "--transitions", "4",
            "--tasks", "1", "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(app, argv)
    assert result.exit_code == 0, result.output
    stored = json.loads((out / "config.json").read_text())
    assert stored["profile"] == "authors"
    assert stored["alpha"] == 0.05 and stored["transitions"] == 4  # the file's, the flag's
    assert stored["episode_end"] == "plan" and stored["retrain_every"] == 10  # the profile's
    assert stored["classifier_options"]["max_iter"] == 30
    assert stored["classifier_options"]["solver"] == "adam"
