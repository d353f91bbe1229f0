"""The contracts of explorers and query policies, as checks that name what is broken.

The run's loop (:mod:`apl.loop`) applies them to every answer a plugin gives during a
run, and :mod:`apl.testing.exploration`'s checkers to the answers they provoke, so a run
refuses exactly what a checker fails:

* an explorer's action is an :class:`~apl.structs.Action` of one of the run's
  controllers, on objects of the state, of the controller's types, with its parameters
  within the controller's bounds (:func:`action_fault`);
* a query policy's query is a list of distinct atoms from those it was offered, the
  ground atoms of the state (:func:`query_fault`). A repeated atom is refused, not counted
  once: the query cost counts what a policy asks, and a policy that asks twice has a bug
  its author should see rather than a cost apl quietly corrects.

:func:`plugin_call` makes an exception raised inside a plugin's method a
:class:`~apl.registry.PluginError` naming the plugin and the method, as the classifier
guard (:class:`apl.learning.classifier.CheckedClassifier`) does for classifiers; the
command prints it as one line, and the run's log.txt keeps its traceback
(:func:`apl.loop.run_log`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Collection, Sequence
from typing import Any, TypeVar

from apl.registry import KINDS, PluginError
from apl.structs import Action, Controller, GroundAtom, State

T = TypeVar("T")

#: how many offending atoms a message names before it says how many more there are
_NAMED = 3


def plugin_call(group: str, name: str, method: str, fn: Callable[..., T], *args: Any) -> T:
    """``fn(*args)``, the method ``method`` of the plugin ``name`` of ``group``; anything
    it raises but a :class:`PluginError` (a classifier's, say, which names its own plugin)
    becomes a PluginError naming this plugin and the method, on one line."""
    try:
        return fn(*args)
    except PluginError:
        raise
    except Exception as err:
        text = " ".join(str(err).split())
        raise PluginError(
            f"{KINDS[group]} plugin {name!r}: {method} raised {type(err).__name__}"
            + (f": {text}" if text else "")
        ) from err


def action_fault(action: object, state: State, controllers: Collection[Controller]) -> str:
    """What is wrong with ``action`` as an explorer's next action in ``state`` (None, which
    ends an episode, is for the caller to have handled); '' when nothing is."""
    if not isinstance(action, Action):
        return f"next_action returned {action!r}, not an Action or None"
    if action.controller not in controllers:
        return f"{action!r}: controller {action.controller.name} is not one of the context's"
    missing = [o.name for o in action.objects if o not in state.objects]
    if missing:
        return f"{action!r}: objects {missing} are not in the state"
    try:
        action.controller.check(action.objects, action.params)
    except ValueError as err:
        return f"{action!r}: {err}"
    return ""


def query_fault(query: object, offered: Collection[GroundAtom]) -> str:
    """What is wrong with ``query`` as a query policy's answer when ``offered`` were the
    atoms it was given; '' when nothing is."""
    if not isinstance(query, list):
        return f"returned {type(query).__name__}, not a list"
    strays = [a for a in query if not isinstance(a, GroundAtom) or a not in offered]
    if strays:
        return f"asked about atoms it was not offered (not of the state): {_named(strays)}"
    repeated = [a for a, n in Counter(query).items() if n > 1]
    if repeated:
        return f"asked about an atom twice in one state: {_named(repeated)}"
    return ""


def _named(items: Sequence[object]) -> str:
    """The first few of ``items``, and how many more there are."""
    named = ", ".join(map(repr, items[:_NAMED]))
    more = len(items) - _NAMED
    return f"{named} and {more} more" if more > 0 else named
