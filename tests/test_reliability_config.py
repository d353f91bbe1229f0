"""Bad configuration is refused before any work starts, in one line, with exit code 2.

Every key of LearnConfig is checked for its type (a TOML string where a number belongs,
``true`` where a count belongs) and every numeric key for its range; unknown keys,
unknown choices and unknown classifier options name the closest valid one. Each case runs
``apl learn --config FILE.toml --out RUN`` and checks that the command wrote nothing: the
run directory does not exist afterwards. Command-line options are checked the same way.
"""

from __future__ import annotations

import typing
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
from reliability_support import apl_here, one_line_error

from apl.config import ConfigError, LearnConfig


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(map(_toml_value, value)) + "]"
    if isinstance(value, float) and value != value:
        return "nan"
    return repr(value)


def _refused(tmp_path: Path, toml: str, *options: str) -> str:
    """The one error line of ``apl learn`` with this config; the run directory not made."""
    config = tmp_path / "config.toml"
    config.write_text(toml)
    run_dir = tmp_path / "run"
    error = one_line_error(
        apl_here("learn", "--config", config, "--out", run_dir, "--json", *options)
    )
    assert not run_dir.exists(), "a refused config must not start the run"
    return error


# --- types: one wrong-typed value for every key -------------------------------------------

HINTS = typing.get_type_hints(LearnConfig)
#: a value of the wrong type for each kind of key: a string where a number belongs, etc.
WRONG: dict[object, Any] = {
    str: 3,
    int: "12",
    float: "fast",
    bool: "yes",
    typing.Mapping[str, Any]: [1],
}


def _wrong_value(key: str) -> Any:
    hint = HINTS[key]
    allowed = [a for a in typing.get_args(hint) if a is not type(None)] or [hint]
    if allowed[0] is int:  # a bool is not a count, though Python thinks it an int
        return True if key == "seed" else WRONG[int]
    return WRONG[allowed[0]]


@pytest.mark.parametrize("key", [f.name for f in fields(LearnConfig)])
def test_every_key_refuses_a_value_of_the_wrong_type(tmp_path: Path, key: str) -> None:
    value = _wrong_value(key)
    error = _refused(tmp_path, f"{key} = {_toml_value(value)}\n")
    assert f"{key} must be " in error and repr(value) in error, error


def test_a_whole_number_is_a_number_but_true_is_not() -> None:
    assert LearnConfig.from_mapping({"timeout": 10}).timeout == 10.0
    assert isinstance(LearnConfig.from_mapping({"timeout": 10}).to_json()["timeout"], float)
    for key in ("transitions", "timeout", "label_noise"):
        with pytest.raises(ConfigError, match=f"{key} must be"):
            LearnConfig.from_mapping({key: True})


# --- ranges, choices and names ------------------------------------------------------------

OUT_OF_RANGE: list[tuple[str, Any, str]] = [
    ("transitions", -1, "transitions must be >= 0"),
    ("max_episodes", -3, "max_episodes must be >= 0"),
    ("seed", -1, "seed must be >= 0"),
    ("alpha", 0.0, "alpha must lie in (0, ln 2"),
    ("alpha", 0.7, "alpha must lie in (0, ln 2"),
    ("alpha", float("nan"), "alpha must lie in (0, ln 2"),
    ("label_noise", 1.5, "label_noise must lie in [0, 1]"),
    ("random_query_p", -0.1, "random_query_p must lie in [0, 1]"),
    ("timeout", 0.0, "timeout must be > 0"),
    ("glib_timeout", -1.0, "glib_timeout must be > 0"),
    ("fit_timeout", 0.0, "fit_timeout must be > 0"),
    ("fit_timeout", float("inf"), "at most 3.1536e+07 s, got inf (leave fit_timeout out"),
    ("fit_timeout", 1e11, "fit_timeout must be > 0 and at most"),
    ("timeout", float("nan"), "timeout must be > 0 and at most"),
    ("transition_noise", -0.5, "transition_noise must be >= 0"),
    ("transition_noise", float("nan"), "transition_noise must be >= 0"),
    ("min_operator_share", 1.0, "min_operator_share must lie in [0, 1)"),
    ("min_operator_share", -0.01, "min_operator_share must lie in [0, 1)"),
    ("effect_checks", -1, "effect_checks must be >= 0"),
    *[(key, 0, f"{key} must be >= 1") for key in (
        "eval_every", "eval_tasks", "demos", "n_abstract", "n_samples", "max_trajs",
        "max_horizon", "glib_goals", "min_operator_data", "sampler_iterations")],
    ("approach", "mian", "unknown approach 'mian'; choose one of main, glib"),
    ("explorer", "greedy", "unknown explorer 'greedy'; choose one of glib, hybrid"),
    ("query_policy", "greedy", "unknown query policy 'greedy'; choose one of all, bald"),
    ("expert", "robot", "unknown expert 'robot'; choose one of oracle, human"),
    ("domain", "../elsewhere", "domain name '../elsewhere' cannot name a folder"),
]  # fmt: skip


@pytest.mark.parametrize(("key", "value", "message"), OUT_OF_RANGE)
def test_out_of_range_values_are_refused(
    tmp_path: Path, key: str, value: Any, message: str
) -> None:
    assert message in _refused(tmp_path, f"{key} = {_toml_value(value)}\n")


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("transitons = 5\n", "unknown key 'transitons'; did you mean 'transitions'?"),
        ("alhpa = 0.1\n", "unknown key 'alhpa'; did you mean 'alpha'?"),
        ("[classifier_options]\nmax_itr = 5\n", "unexpected keyword argument 'max_itr'; "
         "did you mean 'max_iter'?"),
        ("[classifier_options]\nhidden = [-1]\n", "hidden must list layer widths >= 1"),
        ("[classifier_options]\ntol = -1\n", "tol must be >= 0"),
        ('classifier = "forest"\n[classifier_options]\nn_estimator = 5\n',
         "did you mean 'n_estimators'?"),
        ('classifier = "sklearn:sklearn.svm.SVC"\n[classifier_options]\ngama = 1.0\n',
         "sklearn:sklearn.svm.SVC has no option 'gama'; did you mean 'gamma'?"),
        ('classifier = "ensembel"\n', "unknown classifier 'ensembel'; choose one of"),
        ('domain = "pickplace"\n', "unknown domain 'pickplace'; choose one of"),
        ('planner = "fastdownward"\n', "unknown planner 'fastdownward'; choose one of"),
        ('planner = "command"\n[planner_options]\ncommand = "fd {domain} {problem}"\n',
         r"lacks {plan}"),
        ('planner = "command"\n', "command in a config's planner_options table"),
        ("[planner_options]\nmemory_mb = 256\n", "planner plugin 'portfolio' rejected its "
         "options: "),
        # an older build's keys are still read, as the options they became
        ('planner = "command"\nplanner_command = "fd {domain} {problem}"\n', r"lacks {plan}"),
        ('planner_command = "fd {domain} {problem} {plan}"\n[planner_options]\ncommand = "x"\n',
         "give the planner's options in planner_options only, not also as planner_command"),
        ("transitions = \n", "not valid TOML"),
    ],
)  # fmt: skip
def test_unknown_names_are_refused_with_the_closest_valid_one(
    tmp_path: Path, toml: str, message: str
) -> None:
    assert message in _refused(tmp_path, toml)


def test_a_missing_config_file_is_refused(tmp_path: Path) -> None:
    error = one_line_error(apl_here("learn", "--config", tmp_path / "nope.toml"))
    assert f"{tmp_path / 'nope.toml'}: cannot read" in error


def test_a_config_file_that_is_not_text_is_refused(tmp_path: Path) -> None:
    """A binary file given as the config: one line naming it, not a UnicodeDecodeError."""
    config = tmp_path / "config.toml"
    config.write_bytes(b"seed = 1\n\x80\x81\x00binary")
    error = one_line_error(apl_here("learn", "--config", config, "--out", tmp_path / "run"))
    assert f"{config}:2: not TOML: not UTF-8 text" in error, error
    assert not (tmp_path / "run").exists()


# --- command-line options -----------------------------------------------------------------


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--transitions", "-5"], "transitions must be >= 0"),
        (["--transitions", "many"], "Invalid value for '--transitions'"),
        (["--tasks", "0"], "eval_tasks must be >= 1"),
        (["--eval-every", "0"], "eval_every must be >= 1"),
        (["--seed", "-2"], "seed must be >= 0"),
        (["--label-noise", "2"], "label_noise must lie in [0, 1]"),
        (["--approach", "nope"], "unknown approach 'nope'"),
        (["--planner", "command"], "the command planner needs its command"),
        (["--planner-memory", "256"], "unexpected keyword argument 'memory_mb'"),
        (["--frobnicate"], "No such option: --frobnicate"),
    ],
)
def test_learn_options_are_refused_before_any_work(
    tmp_path: Path, options: list[str], message: str
) -> None:
    assert message in _refused(tmp_path, "", *options)


@pytest.mark.parametrize(
    "options",
    [["--tasks", "0"], ["--timeout", "0"], ["--n-abstract", "0"], ["--n-samples", "-1"]],
)
def test_plan_options_are_refused(options: list[str]) -> None:
    error = one_line_error(apl_here("plan", "--oracle", *options))
    assert options[0] in error


def test_resume_refuses_options_it_would_ignore(tmp_path: Path) -> None:
    error = one_line_error(
        apl_here("learn", "--resume", tmp_path, "--transitions", "2000", "--tasks", "5")
    )
    assert "--transitions, --tasks would be ignored" in error


def test_an_older_builds_planner_keys_become_planner_options() -> None:
    """Configs written before planner_options (the committed study cells') still read."""
    old = {"planner": "command", "planner_command": "t {domain} {problem} {plan}",
           "planner_memory_mb": 64}  # fmt: skip
    assert LearnConfig.from_mapping(old).planner_options == {
        "command": "t {domain} {problem} {plan}",
        "memory_mb": 64,
    }
    unset = {"planner_command": None, "planner_memory_mb": None}
    assert LearnConfig.from_mapping(unset) == LearnConfig()
