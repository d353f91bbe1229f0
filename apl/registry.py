"""The plugin registry: built-ins, installed entry points and drop-in folders.

Plugins are found three ways, and only these three:

* built-ins, listed here as lazy ``"module:attribute"`` strings (imported on first use);
* installed packages, through entry points in the groups ``apl.<group>``;
* drop-in folders named with ``--plugins DIR`` or the ``APL_PLUGIN_PATH`` environment
  variable, whose ``.py`` files mark their plugins with :func:`plugin`.

Some groups also take a prefixed name that builds a plugin from its suffix: ``up:NAME`` for
any unified-planning engine, ``sklearn:module.Class`` for any scikit-learn classifier,
``expert:DOMAIN`` for DOMAIN's expert interpretation in place of learned classifiers. A
classifier named ``module:Class`` with no known prefix is taken as ``sklearn:module:Class``.

A plugin that fails to import is reported with its error, never silently skipped: whatever
its import raises, ``SystemExit`` and ``KeyboardInterrupt`` included, is the plugin's fault
and is recorded, unless the user pressed Ctrl-C during it (:func:`_contained`). A name not
found while some plugin file is broken names the broken files in its error. The registry
is an ordinary object made per command, not module-level state.
"""

from __future__ import annotations

import difflib
import functools
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from apl.io import FOLDER_NAME_RULE, is_folder_name
from apl.timelimit import time_limit

GROUPS = ("planners", "classifiers", "domains", "explorers", "query_policies")
#: what one plugin of each group is called in messages ("unknown query policy 'x'")
KINDS = {"planners": "planner", "classifiers": "classifier", "domains": "domain",
         "explorers": "explorer", "query_policies": "query policy"}  # fmt: skip
_MARK = "__apl_plugin__"
#: what a plugin name may be: names end up in run directories' config.json and, for
#: domains, in folder names, so no separators, no "..", no spaces or shell syntax

BUILTINS: dict[str, dict[str, str]] = {
    "planners": {
        "portfolio": "apl.plugins.planners.portfolio:PortfolioPlanner",
        "pyperplan": "apl.plugins.planners.pyperplan_planner:PyperplanPlanner",
        "fast-downward": "apl.plugins.planners.up_engines:FastDownwardPlanner",
        "symk": "apl.plugins.planners.symk:SymkPlanner",
        "command": "apl.plugins.planners.command:CommandPlanner",
    },
    "classifiers": {
        "ensemble": "apl.plugins.classifiers.neural:MLPEnsemble",
        "mlp": "apl.plugins.classifiers.neural:single_mlp",
        "forest": "apl.plugins.classifiers.forest:RandomForest",
    },
    "domains": {
        "pickplace1d": "apl.domains.pickplace1d:PickPlace1D",
        "blocks": "apl.domains.blocks:Blocks",
        "two_rooms": "apl.domains.two_rooms:TwoRooms",
    },
    "explorers": {
        "lookahead": "apl.explore.explorers:lookahead",
        "glib": "apl.explore.explorers:glib",
        "hybrid": "apl.explore.explorers:hybrid",
        "random": "apl.explore.explorers:random_actions",
        "none": "apl.explore.explorers:no_actions",
    },
    "query_policies": {
        "entropy": "apl.explore.query:entropy",
        "all": "apl.explore.query:ask_all",
        "none": "apl.explore.query:ask_none",
        "random": "apl.explore.query:ask_randomly",
        "bald": "apl.explore.query:bald",
    },
}

#: prefix -> "module:factory"; the factory takes the text after the colon
PREFIXES: dict[str, dict[str, str]] = {
    "planners": {"up": "apl.plugins.planners.up_engines:engine_planner"},
    "classifiers": {
        "sklearn": "apl.learning.classifier:sklearn_classifier",
        "expert": "apl.plugins.classifiers.expert:ExpertClassifier",
    },
}

#: the prefix a ``module:Class`` name of the group falls back to when its first part is
#: neither a prefix nor a registered name: ``--classifier mypkg.models:MyEstimator`` is
#: ``sklearn:mypkg.models:MyEstimator``
FALLBACK_PREFIX: dict[str, str] = {"classifiers": "sklearn"}

T = TypeVar("T")

#: seconds a drop-in plugin file's import may take before it is stopped as broken
IMPORT_LIMIT_S = 60.0


class PluginError(Exception):
    """A plugin that cannot be found, imported or used; the message says which and why."""


def plugin(group: str, name: str) -> Callable[[T], T]:
    """Mark a class or factory in a drop-in ``.py`` file as the plugin ``name`` of ``group``."""
    if group not in GROUPS:
        raise PluginError(f"unknown plugin group {group!r}; choose one of {', '.join(GROUPS)}")

    def mark(obj: T) -> T:
        setattr(obj, _MARK, (group, name))
        return obj

    return mark


@contextmanager
def _ctrl_c_watch() -> Iterator[list[int]]:
    """While the block runs, record each SIGINT (the user's Ctrl-C) in the list yielded,
    then act on it as before; only the main thread receives signals, so elsewhere there
    is nothing to watch, and a SIGINT that is ignored needs no watching either."""
    pressed: list[int] = []
    previous = signal.getsignal(signal.SIGINT)
    if threading.current_thread() is not threading.main_thread() or previous in (
        signal.SIG_IGN,
        None,
    ):
        yield pressed
        return

    def record(signum: int, frame: Any) -> None:
        pressed.append(signum)
        if callable(previous):
            previous(signum, frame)
        raise KeyboardInterrupt  # SIG_DFL would end the process; this ends it with the line

    signal.signal(signal.SIGINT, record)
    try:
        yield pressed
    finally:
        signal.signal(signal.SIGINT, previous)


class _ImportFailed(Exception):
    """A plugin module's import raised; the message is ``TYPE: message`` on one line."""


def _contained(load: Callable[[], T]) -> T:
    """``load()`` (a plugin module's import), with anything it raises as :class:`_ImportFailed`.

    ``SystemExit``, ``KeyboardInterrupt`` and every other ``BaseException`` raised by the
    module's own code are its fault, not a reason to end apl; only a ``KeyboardInterrupt``
    while the user really pressed Ctrl-C goes on up.
    """
    with _ctrl_c_watch() as pressed:
        try:
            return load()
        except BaseException as err:
            if pressed and isinstance(err, KeyboardInterrupt):
                raise
            text = " ".join(str(err).split())
            what = f"{type(err).__name__}: {text}" if text else type(err).__name__
            raise _ImportFailed(what) from err


def _import_ref(ref: str) -> Any:
    module, _, attr = ref.partition(":")
    mod = _contained(functools.partial(importlib.import_module, module))
    try:
        return getattr(mod, attr)
    except AttributeError:
        raise PluginError(f"{module} has no attribute {attr!r}") from None


@dataclass
class Registry:
    """Where each plugin name points: a lazy reference or an already-loaded object."""

    entries: dict[str, dict[str, str | Any]] = field(default_factory=dict)
    sources: dict[str, dict[str, str]] = field(default_factory=dict)
    #: source ("file PATH", "entry point REF") -> what is wrong with it, a phrase that
    #: follows "plugin SOURCE": "failed to import: ZeroDivisionError: division by zero"
    broken: dict[str, str] = field(default_factory=dict)
    #: the drop-in folders loaded, absolute
    folders: list[Path] = field(default_factory=list)

    @classmethod
    def discover(cls, plugin_dirs: Iterable[str | Path] = (), use_env: bool = True) -> Registry:
        """Built-ins, then entry points, then drop-in folders (later ones win on a clash)."""
        reg = cls()
        for group in GROUPS:
            for name, ref in BUILTINS[group].items():
                reg._add(group, name, ref, "built-in")
        reg._add_entry_points()
        dirs = [Path(d) for d in plugin_dirs]
        if use_env and os.environ.get("APL_PLUGIN_PATH"):
            dirs += [Path(p) for p in os.environ["APL_PLUGIN_PATH"].split(os.pathsep) if p]
        for d in dirs:
            reg.load_dir(d)
        return reg

    def _add(self, group: str, name: str, ref: str | Any, source: str) -> None:
        if not is_folder_name(name):
            self.broken[source] = (
                f"has an invalid {KINDS[group]} name {name!r}, not registered; {FOLDER_NAME_RULE}"
            )
            return
        self.entries.setdefault(group, {})[name] = ref
        self.sources.setdefault(group, {})[name] = source

    def _add_entry_points(self) -> None:
        for group in GROUPS:
            for ep in importlib.metadata.entry_points(group=f"apl.{group}"):
                self._add(group, ep.name, ep.value, f"entry point {ep.value}")

    def load_dir(self, directory: Path) -> None:
        """Import every ``.py`` file in ``directory`` and register what it marks."""
        if not directory.is_dir():
            raise PluginError(f"plugin folder {directory} does not exist or is not a folder")
        self.folders.append(directory.resolve())
        for path in sorted(directory.glob("*.py")):
            mod_name = f"apl_dropin_{path.stem}"
            try:
                with _guarded_import():
                    module = _contained(functools.partial(_exec_file, mod_name, path))
            except _ImportFailed as err:  # a broken plugin file is reported, not hidden
                sys.modules.pop(mod_name, None)
                self.broken[f"file {path}"] = f"failed to import: {err}"
                continue
            for obj in vars(module).values():
                mark = getattr(obj, _MARK, None)
                if isinstance(mark, tuple) and getattr(obj, "__module__", None) == mod_name:
                    self._add(mark[0], mark[1], obj, f"file {path}")

    def names(self, group: str) -> list[str]:
        return sorted(self.entries.get(group, {}))

    def has(self, group: str, name: str) -> bool:
        """Whether ``name`` is registered in ``group`` or is a prefixed name it builds."""
        prefix, sep, _ = self._prefixed(group, name).partition(":")
        prefixed = bool(sep) and prefix in PREFIXES.get(group, {})
        return prefixed or name in self.entries.get(group, {})

    def _prefixed(self, group: str, name: str) -> str:
        """``name``, or its group's fallback prefix put before it (see FALLBACK_PREFIX)."""
        prefix, sep, _ = name.partition(":")
        fallback = FALLBACK_PREFIX.get(group)
        if (
            sep
            and fallback is not None
            and prefix not in PREFIXES.get(group, {})
            and name not in self.entries.get(group, {})
        ):
            return f"{fallback}:{name}"
        return name

    def module_named(self, group: str, name: str) -> str | None:
        """The module a prefixed name such as ``sklearn:pkg.mod:Class`` (or ``pkg.mod:Class``,
        its fallback spelling) has apl import, or None for any other name."""
        prefix, sep, rest = self._prefixed(group, name).partition(":")
        if not sep or prefix != FALLBACK_PREFIX.get(group) or not rest:
            return None
        module, colon, _ = rest.partition(":")
        return module if colon else rest.rpartition(".")[0] or rest

    def load(self, group: str, name: str) -> Any:
        """The class or factory registered as ``name``; a clear PluginError otherwise."""
        if group not in GROUPS:
            raise PluginError(f"unknown plugin group {group!r}; choose one of {', '.join(GROUPS)}")
        prefix, sep, rest = self._prefixed(group, name).partition(":")
        if sep and prefix in PREFIXES.get(group, {}):
            if not rest:
                raise PluginError(f"{KINDS[group]} name {name!r} needs a name after '{prefix}:'")
            factory = self._resolve(group, prefix, PREFIXES[group][prefix])
            return lambda **kwargs: factory(rest, **kwargs)
        table = self.entries.get(group, {})
        if name not in table:
            choices = ", ".join(self.names(group) + [f"{p}:NAME" for p in PREFIXES.get(group, {})])
            broken = "".join(f"; plugin {source} {why}" for source, why in self.broken.items())
            raise PluginError(f"unknown {KINDS[group]} {name!r}{broken}; choose one of {choices}")
        ref = table[name]
        if isinstance(ref, str):
            obj = self._resolve(group, name, ref)
            table[name] = obj
            return obj
        return ref

    def _resolve(self, group: str, name: str, ref: str) -> Any:
        try:
            return _import_ref(ref)
        except _ImportFailed as err:
            raise PluginError(
                f"{KINDS[group]} plugin {name!r} ({ref}) failed to import: {err}"
            ) from None

    def create(self, group: str, name: str, **kwargs: Any) -> Any:
        """Load ``name`` and call it with ``kwargs``; errors name the plugin."""
        factory = self.load(group, name)
        incomplete = _incomplete(group, name, factory)
        if incomplete:
            raise PluginError(incomplete)
        try:
            return factory(**kwargs)
        except TypeError as err:
            hint = _closest(factory, err)
            raise PluginError(
                f"{KINDS[group]} plugin {name!r} rejected its options: {err}{hint}"
            ) from err

    def check_all(self, group: str) -> dict[str, str]:
        """Import every plugin of ``group``; map each name to 'ok', its import error, or the
        abstract members its class leaves undefined."""
        report: dict[str, str] = {}
        for name in self.names(group):
            try:
                report[name] = _incomplete(group, name, self.load(group, name)) or "ok"
            except PluginError as err:
                report[name] = str(err)
        return report


def _incomplete(group: str, name: str, factory: Any) -> str:
    """Why the plugin class ``factory`` cannot be built, being abstract: the members it
    leaves undefined and the classes that declare them; '' for a complete class or a
    function."""
    missing = (
        sorted(getattr(factory, "__abstractmethods__", ())) if inspect.isclass(factory) else []
    )
    if not missing:
        return ""
    bases = [
        f"{base.__module__}.{base.__qualname__}"
        for base in factory.__mro__
        if any(getattr(vars(base).get(m), "__isabstractmethod__", False) for m in missing)
    ]
    return (
        f"{KINDS[group]} plugin {name!r} ({factory.__qualname__}) leaves abstract members "
        f"undefined: {', '.join(missing)} (required by {', '.join(bases)})"
    )


@contextmanager
def _guarded_import() -> Iterator[None]:
    """While a drop-in file is imported: what it prints goes to stderr (stdout is a
    command's answer, ``--json`` included), ``os._exit`` raises instead of ending apl
    without a word, and an import that runs past :data:`IMPORT_LIMIT_S` is interrupted.
    Each of these is the file's fault, which :func:`_contained` then reports."""

    def no_exit(code: int) -> None:
        raise SystemExit(f"os._exit({code}) called while importing")

    real_exit = os._exit
    os._exit = no_exit  # type: ignore[assignment]
    try:
        with redirect_stdout(sys.stderr), time_limit(IMPORT_LIMIT_S):
            yield
    finally:
        os._exit = real_exit


def _exec_file(mod_name: str, path: Path) -> Any:
    """Import the drop-in file ``path`` as the module ``mod_name``."""
    spec = importlib.util.spec_from_file_location(mod_name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[mod_name] = module
    spec.loader.exec_module(module)
    return module


def _closest(factory: Callable[..., Any], err: TypeError) -> str:
    """'; did you mean ...?' for an unknown keyword close to one ``factory`` takes, or ''.

    Only a factory that names its keywords can say which exist; one taking ``**kwargs``
    passes them on to somewhere this cannot see.
    """
    unknown = re.search(r"unexpected keyword argument '(\w+)'", str(err))
    try:
        params = inspect.signature(factory).parameters.values()
    except (TypeError, ValueError):  # some builtins and C types have no signature
        return ""
    if unknown is None or any(p.kind is p.VAR_KEYWORD for p in params):
        return ""
    names = [p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)]
    close = difflib.get_close_matches(unknown.group(1), names, n=1)
    return f"; did you mean {close[0]!r}?" if close else ""
