"""Reading a PDDL domain back into apl operators, through unified-planning's parser.

This is how a hand-edited ``domain.pddl`` gets back into a run: the text is parsed by
unified-planning, every type, predicate and action is checked against the domain's own
vocabulary, and each action is tied to its controller by the ``; controller:`` comment the
writer puts above it (or, when that comment is gone, by an action name that starts with a
controller's name). Any mismatch is one :class:`PDDLError` naming the file, the line and
what is wrong.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from apl.inputs import InputError, read_input
from apl.operators import Operator
from apl.pddl.writer import Names, apl_name, pddl_name
from apl.structs import Controller, LiftedAtom, Predicate, Type, Variable

#: how deep parentheses may nest: unified-planning's parser recurses about 20 frames a level
#: and fails past 45 or so; a domain apl writes nests 4 deep
MAX_NESTING = 32

_CONTROLLER_COMMENT = re.compile(r";\s*controller:\s*([A-Za-z][A-Za-z0-9_]*)\s*\(([^)]*)\)")
_ACTION = re.compile(r"\(\s*:action\s+([^\s()]+)", re.IGNORECASE)


class PDDLError(ValueError):
    """A PDDL file that cannot be used; the message names the file, line and problem."""


def _line_of(text: str, pattern: str) -> int:
    match = re.search(pattern, text, re.IGNORECASE)
    return text.count("\n", 0, match.start()) + 1 if match else 1


def _controller_comments(text: str) -> dict[str, tuple[str, list[str], int]]:
    """Action name (lower-case) -> (controller name, controller argument names, line)."""
    found: dict[str, tuple[str, list[str], int]] = {}
    pending: tuple[str, list[str], int] | None = None
    for lineno, line in enumerate(text.splitlines(), start=1):
        comment = _CONTROLLER_COMMENT.search(line)
        if comment:
            args = [a.strip() for a in comment.group(2).split(",") if a.strip()]
            pending = (comment.group(1), args, lineno)
            continue
        action = _ACTION.search(line)
        if action:
            if pending is not None:
                found[action.group(1).lower()] = pending
            pending = None
    return found


def read_domain(
    text: str,
    *,
    types: Sequence[Type],
    predicates: Sequence[Predicate],
    controllers: Sequence[Controller],
    source: str = "<domain>",
) -> list[Operator]:
    """Parse ``text`` into operators over the given vocabulary (samplers left empty)."""
    from unified_planning.environment import get_environment
    from unified_planning.io import PDDLReader

    _check_nesting(text, source)
    env = get_environment()
    env.credits_stream = None
    env.error_used_name = False  # PDDL lets an object share a type's name; so does apl
    try:
        problem = PDDLReader().parse_problem_string(text)
    except Exception as err:  # unified-planning raises several error types; all mean "bad PDDL"
        raise PDDLError(_parse_error(err, text, source)) from None

    type_names = Names()
    for t in types:
        type_names.add(t.name)
    pred_by_name = {pddl_name(p.name).lower(): p for p in predicates}
    ctrl_by_name = {c.name.lower(): c for c in controllers}
    type_by_name = {t.name: t for t in types}
    comments = _controller_comments(text)

    operators: list[Operator] = []
    for action in problem.actions:
        line = _line_of(text, rf"\(\s*:action\s+{re.escape(action.name)}\b")
        label = f"action {_original_case(text, action.name)}"
        where = f"{source}:{line}: {label}"
        params: list[Variable] = []
        for p in action.parameters:
            try:
                ptype = type_by_name[type_names.lookup(str(p.type))]
            except KeyError:
                raise PDDLError(f"{where}: parameter ?{p.name} has unknown type {p.type}") from None
            params.append(Variable(f"?{p.name}", ptype))
        by_var = {v.name[1:].lower(): v for v in params}

        pre: list[LiftedAtom] = []
        for cond in action.preconditions:
            conjuncts = cond.args if cond.is_and() else [cond]
            for c in conjuncts:
                if not c.is_fluent_exp():
                    raise PDDLError(
                        f"{where}: only positive atoms are allowed in preconditions, got {c}"
                    )
                pre.append(_lift(c, pred_by_name, by_var, where))
        add: list[LiftedAtom] = []
        delete: list[LiftedAtom] = []
        for eff in action.effects:
            (add if eff.value.is_true() else delete).append(
                _lift(eff.fluent, pred_by_name, by_var, where)
            )

        controller, ctrl_args = _controller_of(
            action.name, comments, ctrl_by_name, by_var, where, (source, label)
        )
        try:
            operators.append(
                Operator(
                    name=apl_name(_original_case(text, action.name)),
                    parameters=tuple(params),
                    preconditions=frozenset(pre),
                    add_effects=frozenset(add),
                    delete_effects=frozenset(delete),
                    controller=controller,
                    controller_args=tuple(ctrl_args),
                )
            )
        except ValueError as err:
            raise PDDLError(f"{where}: {err}") from None
    return operators


def _check_nesting(text: str, source: str) -> None:
    """Refuse parentheses nested deeper than :data:`MAX_NESTING`, at the line where they
    first are, before the parser runs out of stack ("maximum recursion depth exceeded")."""
    depth = 0
    for lineno, line in enumerate(text.splitlines(), start=1):
        for char in line.partition(";")[0]:  # a comment runs to the end of its line
            depth += (char == "(") - (char == ")")
            if depth > MAX_NESTING:
                raise PDDLError(
                    f"{source}:{lineno}: parentheses nested more than {MAX_NESTING} deep; "
                    "apl reads formulas up to that depth"
                )


def _lift(
    node: Any, preds: Mapping[str, Predicate], by_var: Mapping[str, Variable], where: str
) -> LiftedAtom:
    """A unified-planning fluent expression as an apl lifted atom."""
    fluent = node.fluent()
    pred = preds.get(fluent.name.lower())
    if pred is None:
        known = ", ".join(dict.fromkeys(p.name for p in preds.values()))
        raise PDDLError(f"{where}: predicate {fluent.name} is not one of this domain's ({known})")
    try:
        args = [by_var[str(a).lstrip("?").lower()] for a in node.args]
        return LiftedAtom(pred, tuple(args))
    except KeyError as err:
        raise PDDLError(f"{where}: {err} is not a parameter") from None
    except ValueError as err:
        raise PDDLError(f"{where}: {err}") from None


def _controller_of(
    action: str,
    comments: Mapping[str, tuple[str, list[str], int]],
    controllers: Mapping[str, Controller],
    by_var: Mapping[str, Variable],
    where: str,
    source_label: tuple[str, str],
) -> tuple[Controller, list[Variable]]:
    """The controller an action drives and its arguments. An unknown controller is
    reported at the comment's line: (file, "action NAME") is ``source_label``."""
    if action.lower() in comments:
        name, arg_names, line = comments[action.lower()]
        ctrl = controllers.get(name.lower())
        if ctrl is None:
            raise PDDLError(
                f"{source_label[0]}:{line}: {source_label[1]}: controller {name} does not "
                "exist; this domain has "
                f"{', '.join(c.name for c in controllers.values())}"
            )
        try:
            args = [by_var[a.lstrip("?").lower()] for a in arg_names]
        except KeyError as err:
            raise PDDLError(f"{where}: controller argument {err} is not a parameter") from None
        return ctrl, args
    for key, ctrl in sorted(controllers.items(), key=lambda kv: -len(kv[0])):
        if action.lower().startswith(key) and not ctrl.types:
            return ctrl, []
    raise PDDLError(
        f"{where}: no '; controller: NAME(?args)' comment above the action names the controller "
        "it drives; add one"
    )


def _original_case(text: str, name: str) -> str:
    """The action name as written in the file (unified-planning may change its case)."""
    match = re.search(rf"\(\s*:action\s+({re.escape(name)})\b", text, re.IGNORECASE)
    return match.group(1) if match else name


#: where unified-planning's messages say the error is (first line number) and what to cut
_UP_LINE = re.compile(r"line:?\s*(\d+)")
_UP_WHERE = re.compile(
    r"\s*\(at char \d+\),?\s*\(line:\s*\d+,\s*col:\s*\d+\)"  # pyparsing's syntax errors
    r"|\.?\s*(?:found at|Error (?:in expression )?from) line:.*$"  # unified-planning's own
)
_UP_WRAPPED = re.compile(r"^UP\w+\((['\"])(.*)\1\)$")  # an exception's repr in the message
_UNHANDLED = re.compile(r"^Not able to handle: \((\S+)")


def _parse_error(err: Exception, text: str, source: str) -> str:
    """unified-planning's error as one ``FILE:LINE: what`` line, in apl's words.

    Its messages give the location in three different spellings, sometimes wrap another
    exception's repr, and report an undeclared predicate as an expression it cannot handle.
    """
    message = " ".join(str(err).split()) or type(err).__name__
    found = _UP_LINE.search(message)
    message = _UP_WHERE.sub("", message).strip()
    wrapped = _UP_WRAPPED.match(message)
    if wrapped:
        message = wrapped.group(2)
    unhandled = _UNHANDLED.match(message)
    if unhandled:
        name = unhandled.group(1)
        line = text.splitlines()[int(found.group(1)) - 1] if found else ""
        spelled = re.search(re.escape(name), line, re.IGNORECASE)
        name = spelled.group(0) if spelled else name
        message = f"{name} is not a declared predicate (or not an expression apl reads)"
    return f"{source}:{found.group(1)}: {message}" if found else f"{source}: {message}"


def read_domain_file(
    path: Path,
    *,
    types: Sequence[Type],
    predicates: Sequence[Predicate],
    controllers: Sequence[Controller],
) -> list[Operator]:
    try:
        text = read_input(path).decode("utf-8")
    except InputError as err:
        raise PDDLError(f"{path}: {err}") from None
    except UnicodeDecodeError as err:
        line = err.object[: err.start].count(b"\n") + 1
        raise PDDLError(
            f"{path}:{line}: not UTF-8 text (byte 0x{err.object[err.start]:02x}, {err.reason})"
        ) from None
    return read_domain(
        text, types=types, predicates=predicates, controllers=controllers, source=str(path)
    )
