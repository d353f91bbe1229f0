"""The configuration of a learning run: one frozen, typed object with the paper's defaults.

Built by the CLI from options, or read from TOML; every key and value is validated before
any work starts, and an unknown key is refused with the closest valid one. The seven
approaches of the paper are names for (explorer, query policy) pairs; ``explorer`` and
``query_policy`` override the parts. Those two, like ``domain``, ``classifier`` and
``planner``, name plugins: any registered name is taken here, and the registry refuses an
unknown one, with its choices, when the run is built (``apl.loop.build``), since only
then is it known which drop-in folders the run has.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import types
import typing
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from apl.inputs import InputError, read_input
from apl.io import FOLDER_NAME_RULE, is_folder_name
from apl.profiles import PROFILES, profile_keys, under

#: approach -> (explorer, query policy); "no-explore" learns from the initial data only
APPROACHES: dict[str, tuple[str, str]] = {
    "main": ("lookahead", "entropy"),
    "glib": ("glib", "entropy"),
    "random-actions": ("random", "entropy"),
    "no-actions": ("none", "entropy"),
    "ask-all": ("lookahead", "all"),
    "ask-none": ("lookahead", "none"),
    "ask-randomly": ("lookahead", "random"),
    "no-explore": ("none", "none"),
}
#: the paper's seven approaches, in its order (no-explore is apl's learn-from-demos run)
PAPER_APPROACHES = tuple(a for a in APPROACHES if a != "no-explore")
#: the paper's classifier, the ensemble; any other is a departure (LearnConfig.departures)
DEFAULT_CLASSIFIER = "ensemble"
#: Ask Randomly's chance of asking about each ground atom in the paper's appendix, chosen
#: there to about match Main's query rate in its domains
PAPER_RANDOM_QUERY_P = 0.03
#: Ask Randomly's chance per atom that matches Main's query cost in each built-in domain at
#: the paper's protocol (1,000 transitions): Main's mean cost over the atoms of every state
#: an episode visits (docs/deviations.md, item 5). A domain not listed gets the paper's
MATCHED_RANDOM_QUERY_P = {"pickplace1d": 0.076, "two_rooms": 0.066, "blocks": 0.12}
#: Adam steps per sampler fit (the authors' 1,000; apl/learning/sampler_learning.py says why)
SAMPLER_ITERATIONS = 1000
#: sampler initialisations trained together per fit, the best kept (sampler_learning.py)
SAMPLER_RESTARTS = 8
#: Adam steps of a warm-started sampler fit (0: every fit from scratch, as the paper does)
SAMPLER_WARM_ITERATIONS = 250
#: refinement samples per task: the work budget of bilevel planning (apl/planning/bilevel.py)
MAX_SAMPLES = 2000
#: refinement samples per GLIB goal plan: a count, not the clock, decides each plan, so a
#: run does not depend on the machine's load; 30 is above what plans that reach their goal
#: use, and the 1-s clock binds only on a machine over 4x slower (docs/reliability.md)
GLIB_MAX_SAMPLES = 30
EXPERTS = ("oracle", "human")
#: how an exploration episode ends: at the domain's horizon, the paper's h (the explorer
#: planning again whenever its plan runs out), or with the explorer's first plan, as in
#: the authors' code
EPISODE_ENDS = ("horizon", "plan")
#: which atoms of a visited state the lookahead's score sums the entropy of: all ground
#: atoms (the paper's Algorithm 1), or those classified true (the authors' code)
LOOKAHEAD_ATOMS = ("all", "true")


class ConfigError(ValueError):
    """A configuration key or value that cannot be used; the message says how to fix it."""


def _check_counts(config: LearnConfig) -> None:
    """Refuse a count so large that the run would never get going or never end."""
    for name, value in ((f.name, getattr(config, f.name)) for f in fields(config)):
        if not isinstance(value, int) or isinstance(value, bool):
            continue
        cap = MAX_TASKS if name in ("eval_tasks", "demos", "explore_tasks") else MAX_COUNT
        if name != "seed" and value > cap:
            raise ConfigError(f"{name} must be at most {cap:,}, got {value:,}")


def check_alpha(alpha: float) -> float:
    """The query threshold α, in nats. An atom's entropy lies in [0, ln 2], so α must lie
    in (0, ln 2]; the config and the query policies built without one both check it here."""
    if not 0.0 < alpha <= math.log(2):
        raise ConfigError(f"alpha must lie in (0, ln 2 = {math.log(2):.4f}], got {alpha}")
    return alpha


def check_probability(name: str, value: float) -> float:
    """A probability setting (``label_noise``, ``random_query_p``), checked once for the
    config and for the experts and policies made without one."""
    if not 0.0 <= value <= 1.0:
        raise ConfigError(f"{name} must lie in [0, 1] (a probability), got {value}")
    return value


#: the longest time limit a config may set (a year): the operating system's interval timer,
#: which enforces ``fit_timeout``, refuses values past about 1e10 s
MAX_SECONDS = 365 * 24 * 3600.0
#: the most tasks of one stream a config or command may ask for (evaluation tasks,
#: demonstrations, a task's index): the paper's are 50, and sampling them is the work of
#: seconds to a minute (Blocks builds a PyBullet scene for each)
MAX_TASKS = 1000
#: the largest value any other count may take (transitions, samples, iterations): past
#: it a run would not end in a lifetime, so a value that large is a typo
MAX_COUNT = 10**7


@dataclass(frozen=True)
class LearnConfig:
    """Everything that decides a run. Two runs with equal configs give equal metrics."""

    domain: str = "pickplace1d"
    #: the domain plugin's options, e.g. ``{dial = "moving", fingers = "metres"}`` for
    #: Two Rooms' departures from the authors' setup (docs/deviations.md)
    domain_options: Mapping[str, Any] = field(default_factory=dict)
    approach: str = "main"
    explorer: str | None = None
    #: the explorer plugin's options, e.g. ``{max_trajs = 50}`` for ``lookahead``; each
    #: built-in's are its constructor's (docs/plugins.md), and win over the top-level keys
    #: it otherwise reads; the plugin refuses those it does not take
    explorer_options: Mapping[str, Any] = field(default_factory=dict)
    query_policy: str | None = None
    #: the query policy plugin's options, e.g. ``{alpha = 0.1}`` for ``entropy``, as
    #: ``explorer_options`` are the explorer's
    query_policy_options: Mapping[str, Any] = field(default_factory=dict)
    classifier: str = DEFAULT_CLASSIFIER
    classifier_options: Mapping[str, Any] = field(default_factory=dict)
    planner: str = "portfolio"
    #: the planner plugin's options, e.g. ``{command = "TOOL {domain} {problem} {plan}",
    #: memory_mb = 512}`` for ``command``; the plugin refuses those it does not take
    planner_options: Mapping[str, Any] = field(default_factory=dict)
    seed: int = 0
    #: exploration budget in environment transitions (the paper's 1,000)
    transitions: int = 1000
    #: evaluate after every this many episodes (and always after the last)
    eval_every: int = 1
    eval_tasks: int = 50
    #: evaluate in forked children beside the next episode (same results, less wall time)
    background_eval: bool = True
    #: how many forked children judge an evaluation's tasks, each taking the next task left
    #: (same results but for tasks a time limit decides; two halve an evaluation that
    #: outlasts the episode beside it)
    eval_workers: int = 2
    demos: int = 50
    #: planning CPU seconds per evaluation task; the wall clock stops one at 5x that
    #: (apl.planning.clock)
    timeout: float = 10.0
    n_abstract: int = 8
    n_samples: int = 10
    #: refinement samples per task, the work budget that decides planning (bilevel.py)
    max_samples: int = MAX_SAMPLES
    alpha: float = 0.05
    #: Ask Randomly's chance per atom; None: the domain's matched rate (:attr:`query_p`)
    random_query_p: float | None = None
    max_trajs: int = 100
    max_horizon: int = 2
    glib_goals: int = 10
    #: refinement samples per GLIB goal plan, the work budget that decides it; glib_timeout
    #: is its safety net (see loop.explorer_context)
    glib_max_samples: int = GLIB_MAX_SAMPLES
    glib_timeout: float = 1.0
    min_operator_data: int = 10
    #: an operator also needs this share of the transitions that changed the abstract
    #: state; 0, the paper's setting, keeps every one with min_operator_data
    #: (apl.learning.operator_learning)
    min_operator_share: float = 0.0
    #: after each episode's retraining, ask the expert about the effects of each learned
    #: operator's first this many transitions; 0, the paper's setting, asks nothing of
    #: the kind (apl.explore.effects; not after the first training, on the demonstrations)
    effect_checks: int = 0
    sampler_iterations: int = SAMPLER_ITERATIONS
    sampler_restarts: int = SAMPLER_RESTARTS
    sampler_warm_iterations: int = SAMPLER_WARM_ITERATIONS
    expert: str = "oracle"
    label_noise: float = 0.0
    transition_noise: float = 0.0
    #: cap on episodes; by default budget / horizon (budget / max_horizon with
    #: ``episode_end = "plan"``), which bounds runs that take no actions
    max_episodes: int | None = None
    #: "horizon": an episode runs up to the domain's horizon (the paper's 3 / 8 / 20
    #: steps), the explorer planning again whenever its plan runs out; "plan": it ends when
    #: the explorer's first plan does, at most ``max_horizon`` steps of lookahead (the
    #: authors' code; apl.explore.explorers)
    episode_end: str = "horizon"
    #: 0: each episode starts from a fresh task of the exploration stream (the paper's
    #: sampled initial state); N: from one of a fixed pool of the stream's first N tasks,
    #: drawn uniformly with replacement (the authors' code: their 50 training tasks)
    explore_tasks: int = 0
    #: whether the atoms queries and the lookahead's score consider include groundings
    #: with a repeated object (``On(b, b)``, as the authors' code grounds them); operators,
    #: abstract states and planning ground over distinct objects either way
    repeated_objects: bool = False
    #: the atoms of a visited state whose entropy the lookahead sums: "all" (the paper's
    #: Algorithm 1) or "true", those classified true (the authors' code)
    lookahead_atoms: str = "all"
    #: retrain after every this many episodes (the paper: 1; the authors' code: 10), and
    #: always after the last; evaluations between retrainings use the current models
    retrain_every: int = 1
    #: seconds one classifier fit may take before the run stops with an error; None: no limit
    fit_timeout: float | None = None
    #: the preset of keys the config was built on (apl.profiles): "authors" takes the
    #: authors' code's side of every departure that is an option; None: apl's defaults.
    #: :meth:`from_mapping` lays it under the keys given, which win
    profile: str | None = None

    def __post_init__(self) -> None:
        _check_types(self)
        if not is_folder_name(self.domain):  # it names the default run folder, a sweep's folders
            raise ConfigError(
                f"domain name {self.domain!r} cannot name a folder: {FOLDER_NAME_RULE}"
            )
        _choice("approach", self.approach, APPROACHES)
        _choice("expert", self.expert, EXPERTS)
        _choice("episode_end", self.episode_end, EPISODE_ENDS)
        _choice("lookahead_atoms", self.lookahead_atoms, LOOKAHEAD_ATOMS)
        if self.profile is not None:
            _choice("profile", self.profile, PROFILES)
        for name in ("seed", "transitions", "max_episodes", "sampler_warm_iterations",
                     "effect_checks", "explore_tasks"):  # fmt: skip
            value = getattr(self, name)
            if value is not None and value < 0:
                raise ConfigError(f"{name} must be >= 0, got {value}")
        for name in ("eval_every", "eval_tasks", "demos", "n_abstract", "n_samples",
                     "max_trajs", "max_horizon", "glib_goals", "glib_max_samples",
                     "min_operator_data", "max_samples", "sampler_iterations",
                     "sampler_restarts", "eval_workers", "retrain_every"):  # fmt: skip
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be >= 1, got {getattr(self, name)}")
        _check_counts(self)
        check_alpha(self.alpha)
        check_probability("label_noise", self.label_noise)
        if self.random_query_p is not None:
            check_probability("random_query_p", self.random_query_p)
        if not 0.0 <= self.min_operator_share < 1.0:
            raise ConfigError(
                f"min_operator_share must lie in [0, 1) (a share of the data), "
                f"got {self.min_operator_share}"
            )
        for name in ("timeout", "glib_timeout", "fit_timeout"):
            value = getattr(self, name)
            # setitimer refuses seconds past about 1e10 (fit_timeout is one): say it here
            if value is not None and not 0 < value <= MAX_SECONDS:
                raise ConfigError(
                    f"{name} must be > 0 and at most {MAX_SECONDS:g} s, got {value}"
                    + (" (leave fit_timeout out for no limit)" if name == "fit_timeout" else "")
                )
        if not 0 <= self.transition_noise < math.inf:
            raise ConfigError(f"transition_noise must be >= 0, got {self.transition_noise}")

    @property
    def explorer_name(self) -> str:
        return self.explorer or APPROACHES[self.approach][0]

    @property
    def query_policy_name(self) -> str:
        return self.query_policy or APPROACHES[self.approach][1]

    @property
    def query_p(self) -> float:
        """Ask Randomly's chance per atom: ``random_query_p``, or where it is None the rate
        that matches Main's query cost in this domain (:data:`MATCHED_RANDOM_QUERY_P`)."""
        return self.matched_query_p if self.random_query_p is None else self.random_query_p

    @property
    def matched_query_p(self) -> float:
        """The rate that matches Main's query cost in this domain (the paper's elsewhere)."""
        return MATCHED_RANDOM_QUERY_P.get(self.domain, PAPER_RANDOM_QUERY_P)

    @property
    def explorer_departs(self) -> bool:
        """Whether the explorer is not the approach's own (``--explorer hybrid``)."""
        return self.explorer_name != APPROACHES[self.approach][0]

    @property
    def query_policy_departs(self) -> bool:
        """Whether the query policy is not the approach's own (``--query-policy bald``)."""
        return self.query_policy_name != APPROACHES[self.approach][1]

    def departures(self) -> list[tuple[str, str]]:
        """How this run departs from the paper's setup for its approach, as (setting,
        value) pairs in a fixed order: an explorer or query policy other than the
        approach's (apl's own, beyond the paper), then the explorer's and the query
        policy's options where a table gives any (``max_trajs-50``: whatever they set,
        they name their own cell), then random queries' rate where it is
        not the domain's matched one, then the three settings the paper varies
        (classifier, label noise, transition noise), then apl's operator filter
        (``min_operator_share``) and effect checks (``effect_checks``), both beyond the
        paper, then the authors' settings where the paper's differ (``episode_end``,
        ``explore_tasks``, ``repeated_objects``, ``lookahead_atoms``, ``retrain_every``).
        Results cells
        (:func:`apl.results.cell_name`) and report lines
        (:func:`apl.report.runs.condition`) are named from these."""
        found = [("profile", self.profile)] if self.profile is not None else []
        if self.explorer_departs:
            found.append(("explorer", self.explorer_name))
        if self.query_policy_departs:
            found.append(("query policy", self.query_policy_name))
        for setting, options in (
            ("explorer options", self.explorer_options),
            ("query policy options", self.query_policy_options),
        ):
            if options:
                found.append((setting, _options_text(options)))
        if self.query_policy_name == "random" and self.query_p != self.matched_query_p:
            found.append(("random query p", f"{self.query_p:g}"))
        if self.classifier != DEFAULT_CLASSIFIER:
            found.append(("classifier", self.classifier))
        if self.label_noise > 0:
            found.append(("label noise", f"{self.label_noise:g}"))
        if self.transition_noise > 0:
            found.append(("transition noise", f"{self.transition_noise:g}"))
        if self.min_operator_share > 0:
            found.append(("operator share", f"{self.min_operator_share:g}"))
        if self.effect_checks > 0:
            found.append(("effect checks", str(self.effect_checks)))
        found += self._authors_settings()
        if self.profile is None:
            return found
        own = LearnConfig.from_mapping(
            {"profile": self.profile, "domain": self.domain, "approach": self.approach}
        )
        return [pair for pair in found if pair[0] == "profile" or pair not in own._unprofiled()]

    def _unprofiled(self) -> list[tuple[str, str]]:
        """:meth:`departures` as if no profile were named: what the profile's own keys set."""
        return replace(self, profile=None).departures()

    def _authors_settings(self) -> list[tuple[str, str]]:
        """The settings of the authors' code this run takes where the paper says otherwise
        (docs/deviations.md), as :meth:`departures` pairs."""
        found = []
        if self.episode_end != EPISODE_ENDS[0]:
            found.append(("episode end", self.episode_end))
        if self.explore_tasks > 0:
            found.append(("explore tasks", str(self.explore_tasks)))
        if self.repeated_objects:
            found.append(("repeated objects", "true"))
        if self.lookahead_atoms != LOOKAHEAD_ATOMS[0]:
            found.append(("lookahead atoms", self.lookahead_atoms))
        if self.retrain_every > 1:
            found.append(("retrain every", str(self.retrain_every)))
        return found

    def to_json(self) -> dict[str, Any]:
        data = asdict(self)
        for name in OPTION_TABLES:
            data[name] = dict(getattr(self, name))
        return data

    def replace(self, **changes: Any) -> LearnConfig:
        return replace(self, **changes)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "config") -> LearnConfig:
        """Build from a mapping, refusing unknown keys with the closest valid one; the keys
        of an older build's config (a committed study cell's) are read as what they became."""
        data = _upgraded(data, source)
        if isinstance(data.get("profile"), str) and data["profile"] in PROFILES:
            domain = data.get("domain", cls.domain)
            data = under(profile_keys(data["profile"], str(domain)), data)
        valid = {f.name for f in fields(cls)}
        for key in data:
            if key not in valid:
                close = difflib.get_close_matches(key, sorted(valid), n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise ConfigError(f"{source}: unknown key {key!r}{hint}")
        try:
            return cls(**data)
        except (TypeError, ConfigError) as err:  # a value's error names where it came from
            raise ConfigError(f"{source}: {err}") from None

    @classmethod
    def from_toml(cls, path: Path) -> LearnConfig:
        return cls.from_mapping(cls.read_toml(path), source=str(path))

    @classmethod
    def read_toml(cls, path: Path) -> dict[str, Any]:
        """The keys a TOML config file gives, checked as a config; a command puts its own
        flags over them, and a ``profile`` the file names goes under both."""
        try:
            data = tomllib.loads(read_input(path).decode("utf-8"))
        except InputError as err:
            raise ConfigError(f"{path}: {err}") from None
        except RecursionError:
            raise ConfigError(f"{path}: not a config: its values nest too deep") from None
        except UnicodeDecodeError as err:  # a binary file, say
            line = err.object[: err.start].count(b"\n") + 1
            raise ConfigError(f"{path}:{line}: not TOML: not UTF-8 text ({err.reason})") from None
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"{path}: not valid TOML: {err}") from None
        cls.from_mapping(data, source=str(path))
        return dict(_upgraded(data, str(path)))


#: keys that older builds' configs have (the study's committed cells), and the planner
#: option each became
_PLANNER_KEYS = {"planner_command": "command", "planner_memory_mb": "memory_mb"}


def _upgraded(data: Mapping[str, Any], source: str) -> Mapping[str, Any]:
    """``data`` with an older build's planner keys moved into ``planner_options`` (their
    None, the old default, means not given)."""
    if not any(key in data for key in _PLANNER_KEYS):
        return data
    moved = {_PLANNER_KEYS[k]: v for k, v in data.items() if k in _PLANNER_KEYS and v is not None}
    upgraded = {k: v for k, v in data.items() if k not in _PLANNER_KEYS}
    if moved:
        if "planner_options" in data:
            raise ConfigError(
                f"{source}: give the planner's options in planner_options only, not also as "
                f"{', '.join(k for k in _PLANNER_KEYS if k in data)}"
            )
        upgraded["planner_options"] = moved
    return upgraded


_KIND_NAMES = {str: "a string", int: "an integer", float: "a number", type(None): "none",
               bool: "true or false", Mapping: "a table of options"}  # fmt: skip


def _options_text(options: Mapping[str, Any]) -> str:
    """A plugin's options as a departure's value that can name a folder:
    ``{margin = 0.1, cap = 2}`` -> ``cap-2-margin-0.1``."""
    words = []
    for key, value in sorted(options.items()):
        text = f"{value:g}" if isinstance(value, float) else str(value)
        words.append(f"{key}-{text.lower() if isinstance(value, bool) else text}")
    return _UNSAFE.sub("_", "-".join(words))


#: what may not be in a folder name's part (apl.io.FOLDER_NAME_RULE), runs of dots included
_UNSAFE = re.compile(r"[^A-Za-z0-9_.-]+|\.\.+")


def _check_types(config: LearnConfig) -> None:
    """Refuse a value of the wrong type (TOML's ``transitions = "12"``, ``seed = true``).

    An int where a float is expected is taken as that float (TOML writes ``timeout = 10``);
    a bool is never taken as a number, though Python counts it as an int.
    """
    hints = typing.get_type_hints(LearnConfig)
    for f in fields(config):
        value = getattr(config, f.name)
        allowed = _allowed(hints[f.name])
        if float in allowed and isinstance(value, int) and not isinstance(value, bool):
            object.__setattr__(config, f.name, float(value))
        elif not any(_is(value, kind) for kind in allowed):
            names = " or ".join(_KIND_NAMES.get(k, k.__name__) for k in allowed)
            raise ConfigError(f"{f.name} must be {names}, got {value!r}")
    for name in OPTION_TABLES:
        for key in getattr(config, name):
            if not isinstance(key, str):
                raise ConfigError(f"{name} keys must be strings, got {key!r}")


#: the config's tables of a plugin's own options (a TOML file's ``[classifier_options]``)
OPTION_TABLES = ("domain_options", "classifier_options", "planner_options",
                  "explorer_options", "query_policy_options")  # fmt: skip

#: the domain options that give a run an older build made (its config.json has no
#: ``domain_options``) the domain it was made with: the moving dial and the fingers in
#: metres, before the domains followed the authors (docs/deviations.md)
LEGACY_DOMAIN_OPTIONS: dict[str, dict[str, str]] = {
    "two_rooms": {"dial": "moving", "fingers": "metres"},
    "blocks": {"fingers": "metres"},
}


def _allowed(hint: Any) -> list[type]:
    """The plain classes a field's annotation allows: ``int | None`` -> [int, NoneType]."""
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        return [k for arg in typing.get_args(hint) for k in _allowed(arg)]
    origin = typing.get_origin(hint)
    return [origin if origin is not None else hint]


def _is(value: Any, kind: type) -> bool:
    if kind in (int, float) and isinstance(value, bool):
        return False
    return isinstance(value, kind)


def _choice(key: str, value: str, choices: Mapping[str, object] | tuple[str, ...]) -> None:
    if value not in choices:
        raise ConfigError(f"unknown {key} {value!r}; choose one of {', '.join(choices)}")
