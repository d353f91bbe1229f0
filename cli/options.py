"""Options whose choices ``--help`` lists and the shell completes, and LearnConfig's defaults.

An option that names a plugin (``--domain``, ``--classifier``, ``--planner``,
``--explorer``, ``--query-policy``) lists the built-in and installed names in its help and
completes those and the drop-in plugins of ``--plugins`` folders and ``APL_PLUGIN_PATH``;
it stays a free string, so a drop-in name is accepted and an unknown one is refused by the
registry with its choices. An option with a fixed set of names (``--approach``,
``--expert``) lists and completes the names in apl.config, which refuses the others.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields
from typing import Any

import typer

from apl.config import OPTION_TABLES, LearnConfig
from apl.profiles import PROFILES
from apl.registry import FALLBACK_PREFIX, PREFIXES, PluginError, Registry

Completer = Callable[[typer.Context, str], list[str]]


@functools.cache
def _installed() -> Registry:
    """The built-in and installed plugins (drop-in folders are a command's ``--plugins``)."""
    return Registry.discover(use_env=False)


def plugin_names(group: str) -> list[str]:
    """``group``'s built-in and installed plugin names, then its prefixed forms (``up:NAME``),
    and ``module:Class`` where the group takes one (:data:`apl.registry.FALLBACK_PREFIX`)."""
    prefixed = [f"{p}:NAME" for p in PREFIXES.get(group, {})]
    return _installed().names(group) + prefixed + ["module:Class"] * (group in FALLBACK_PREFIX)


def _complete_plugins(group: str) -> Completer:
    def complete(ctx: typer.Context, incomplete: str) -> list[str]:
        try:
            reg = Registry.discover(ctx.params.get("plugins") or [])
        except PluginError:  # a --plugins folder that is not there: complete the others
            reg = _installed()
        names = reg.names(group) + [f"{p}:" for p in PREFIXES.get(group, {})]
        return [n for n in names if n.startswith(incomplete)]

    return complete


def _complete_fixed(names: Sequence[str]) -> Completer:
    def complete(ctx: typer.Context, incomplete: str) -> list[str]:
        return [n for n in names if n.startswith(incomplete)]

    return complete


def plugin_choice(group: str, what: str) -> dict[str, Any]:
    """``help`` and ``autocompletion`` for an option that names a plugin of ``group``."""
    names = ", ".join(plugin_names(group))
    return {
        "help": f"{what}: {names}, or a drop-in plugin's name (see `apl plugins`).",
        "autocompletion": _complete_plugins(group),
    }


def fixed_choice(names: Sequence[str], what: str) -> dict[str, Any]:
    """``help`` and ``autocompletion`` for an option that takes one of ``names``."""
    return {"help": f"{what}: {', '.join(names)}.", "autocompletion": _complete_fixed(names)}


def learn_option(key: str, *flags: str, **kwargs: Any) -> Any:
    """An option for LearnConfig's ``key`` whose default is LearnConfig's (read it back with
    :func:`from_command_line`, so that a ``--config`` file's value holds where not given)."""
    (spec,) = [f for f in fields(LearnConfig) if f.name == key]
    return typer.Option(spec.default, *flags, **kwargs)


def from_command_line(ctx: typer.Context, keys: Mapping[str, str]) -> dict[str, Any]:
    """``{config key: value}`` for each parameter of ``keys`` (parameter name -> LearnConfig
    key) that the command line gave, not those left at their defaults."""
    sources = {param: ctx.get_parameter_source(param) for param in keys}
    # by name: typer's vendored click has its own ParameterSource, which is not click's
    return {
        key: ctx.params[param]
        for param, key in keys.items()
        if getattr(sources[param], "name", "DEFAULT") != "DEFAULT"
    }


ConfigOption = typer.Option(
    None,
    help="TOML file with LearnConfig keys, and the plugins' options as its tables "
    f"{', '.join(OPTION_TABLES[:-1])} and {OPTION_TABLES[-1]} (docs/plugins.md).",
)


def profile_option() -> Any:
    """``--profile``: a preset of config keys under the others (apl.profiles)."""
    return learn_option(
        "profile",
        show_default="apl's defaults",
        **fixed_choice(PROFILES, "Preset of keys under --config's and the flags'"),
    )


#: the options ``apl learn`` and ``apl sweep`` share, each a LearnConfig key
ExplorerOption = learn_option(
    "explorer", show_default="the approach's", **plugin_choice("explorers", "Explorer")
)
QueryPolicyOption = learn_option(
    "query_policy", show_default="the approach's", **plugin_choice("query_policies", "Query policy")
)
ClassifierOption = learn_option(
    "classifier", **plugin_choice("classifiers", "Predicate classifier")
)
PlannerOption = learn_option("planner", **plugin_choice("planners", "Task planner"))
TransitionsOption = learn_option("transitions", help="Exploration budget in transitions.")
EvalEveryOption = learn_option("eval_every", help="Evaluate every this many episodes.")
EvalTasksOption = learn_option("eval_tasks", "--tasks", help="Evaluation tasks.")
MaxEpisodesOption = learn_option(
    "max_episodes", show_default="budget / horizon", help="Cap on episodes."
)
LabelNoiseOption = learn_option(
    "label_noise", help="Flip each expert answer with this probability."
)
TransitionNoiseOption = learn_option(
    "transition_noise", help="Std of placed-block noise, PickPlace1D."
)

#: the planner options that have flags of their own (``--planner-command``,
#: ``--planner-memory``): parameter name -> option of the ``command`` planner
PLANNER_FLAGS = {"planner_command": "command", "planner_memory": "memory_mb"}
PlannerCommandOption = typer.Option(
    None,
    "--planner-command",
    help="Command template for --planner command: TOOL {domain} {problem} {plan}.",
)
PlannerMemoryOption = typer.Option(
    None, "--planner-memory", min=1, help="Memory cap in MiB of --planner command's process."
)


def planner_flags(ctx: typer.Context) -> dict[str, Any]:
    """``{planner option: value}`` for each of :data:`PLANNER_FLAGS` the command line gave."""
    return {
        option: ctx.params[param]
        for param, option in PLANNER_FLAGS.items()
        if ctx.params.get(param) is not None
    }


def with_planner_flags(ctx: typer.Context, config: Mapping[str, Any]) -> dict[str, Any]:
    """``config`` (LearnConfig keys) with the planner flags given, over its planner_options."""
    given = planner_flags(ctx)
    if not given:
        return dict(config)
    return {**config, "planner_options": {**config.get("planner_options", {}), **given}}
