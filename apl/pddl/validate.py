"""Whether a plan solves a PDDL problem, and where it fails: unified-planning's validator.

The domain and problem are parsed by unified-planning's ``PDDLReader``, each line of the
plan by its plan parser (one ``(action arg ...)`` step a line; blank lines and ``;``
comments, such as Fast Downward's cost line, are skipped), and the plan is validated by
its ``sequential_plan_validator``. Names are matched case-insensitively, as PDDL's are.

:func:`validate` says, in one line, that the plan is valid, or which step fails and why:
a step naming an action or object the files do not have, or arguments of the wrong number
or types; a step whose preconditions do not hold (those that do not are listed); or a
plan whose steps all apply but whose end state misses goal atoms (those are listed). A
domain, problem or plan file that cannot be read or parsed is a :class:`PlanFileError`.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apl.inputs import InputError, read_input
from apl.pddl.reader import _parse_error as parse_error


class PlanFileError(ValueError):
    """A domain, problem or plan file that cannot be read or parsed (one line)."""


@dataclass(frozen=True)
class Verdict:
    """A plan's verdict: valid or not, and the one line that says so."""

    valid: bool
    message: str


def validate(domain: Path, problem: Path, plan: Path) -> Verdict:
    """The verdict of unified-planning's validator on the plan file ``plan`` for the
    problem file ``problem`` of the domain file ``domain``."""
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.engines.results import FailedValidationReason
    from unified_planning.plans import SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    texts = _text(domain), _text(problem)
    up_problem = _parse(*texts, domain, problem)
    spelled = _spelling(*texts)
    steps: list[str] = []
    actions: list[Any] = []
    for number, line in _lines(_text(plan)):
        step = _step(up_problem, line)
        where = f"step {len(steps) + 1}" + ("" if number == len(steps) + 1 else f" (line {number})")
        steps.append(f"{where}, {line}")
        if isinstance(step, str):
            return Verdict(False, f"invalid: {steps[-1]}: {step}")
        actions.append(step)
    with PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(up_problem, SequentialPlan(actions))
    if result.status == ValidationResultStatus.VALID:
        return Verdict(True, f"valid: {_steps(len(steps))} reach the goal of {up_problem.name}")
    state = result.trace[-1]
    if result.reason == FailedValidationReason.INAPPLICABLE_ACTION:
        index = len(result.trace) - 1  # the trace holds the states before the failing step
        false = _false_preconditions(up_problem, state, result.inapplicable_action)
        why = _listed(false, "precondition", spelled) if false else result.log_messages[0].message
        return Verdict(False, f"invalid: {steps[index]}: {why}")
    missing = _listed(_false_goals(up_problem, state), "goal", spelled)
    done = (
        f"{_steps(len(steps))} apply but do not" if steps else "the plan has no steps: it does not"
    )
    return Verdict(False, f"invalid: {done} reach the goal: {missing}")


def _text(path: Path) -> str:
    try:
        return read_input(path).decode("utf-8")
    except (InputError, UnicodeDecodeError) as err:
        raise PlanFileError(f"{path}: {err}") from None


def _parse(domain: str, problem: str, domain_path: Path, problem_path: Path) -> Any:
    """The unified-planning problem of the two files; a parse error names the file."""
    from unified_planning.environment import get_environment
    from unified_planning.io import PDDLReader

    env = get_environment()
    env.credits_stream = None
    env.error_used_name = False  # PDDL lets an object share a type's name (no warning, then)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "Name .* already defined", UserWarning)
        try:
            PDDLReader(env).parse_problem_string(domain)
        except Exception as err:  # unified-planning raises several error types: "bad PDDL"
            raise PlanFileError(parse_error(err, domain, str(domain_path))) from None
        try:
            return PDDLReader(env).parse_problem_string(domain, problem)
        except Exception as err:
            raise PlanFileError(parse_error(err, problem, str(problem_path))) from None


def _lines(plan: str) -> list[tuple[int, str]]:
    """(line number, step) of each line that is not blank or a ``;`` comment."""
    found = []
    for number, line in enumerate(plan.splitlines(), start=1):
        step = line.partition(";")[0].strip()
        if step:
            found.append((number, step))
    return found


def _step(problem: Any, line: str) -> Any:
    """The action instance a plan line names, or why it names none."""
    from unified_planning.exceptions import UPException, UPTypeError
    from unified_planning.io import PDDLReader
    from unified_planning.plans import SequentialPlan

    words = line.strip("()").split()
    try:
        plan = PDDLReader(problem.environment).parse_plan_string(problem, line)
    except AssertionError:  # unified-planning's check of the number of arguments
        action = problem.action(words[0].lower())
        return f"{words[0]} takes {len(action.parameters)} arguments, got {len(words) - 1}"
    except UPTypeError:
        return _mistyped(problem, words)
    except UPException as err:
        return _reason(str(err), words)
    if not isinstance(plan, SequentialPlan) or len(plan.actions) != 1:
        return "not a step (action arg ...)"
    return plan.actions[0]


def _reason(message: str, words: list[str]) -> str:
    """unified-planning's message for a step it cannot read, in apl's words."""
    if message.startswith("Action of name"):
        return f"the domain has no action {words[0]}"
    if message.startswith("Object of name"):
        name = message.split(":", 1)[1].split()[0]
        return f"the problem has no object {name}"
    if "Cannot interpret" in message:
        return "not a step (action arg ...)"
    return message.replace("Incompatible parameter type assignment. ", "")


def _mistyped(problem: Any, words: list[str]) -> str:
    """Which argument of a step has a type its parameter does not take."""
    action = problem.action(words[0].lower())
    for i, (name, param) in enumerate(zip(words[1:], action.parameters, strict=True), 1):
        kind = problem.object(name.lower()).type
        if not param.type.is_compatible(kind):
            return f"argument {i}, {name}, is a {kind}, not a {param.type}"
    return "its arguments' types do not fit the action's parameters"


def _false_preconditions(problem: Any, state: Any, action: Any) -> list[Any]:
    from unified_planning.engines.sequential_simulator import UPSequentialSimulator

    simulator = UPSequentialSimulator(problem, error_on_failed_checks=False)
    false, _reason = simulator.get_unsatisfied_conditions(state, action)
    return list(false)


def _false_goals(problem: Any, state: Any) -> list[Any]:
    """The goal's conjuncts that are false in ``state``."""
    from unified_planning.model.walkers import StateEvaluator

    evaluate = StateEvaluator(problem).evaluate
    conjuncts = []
    for goal in problem.goals:
        conjuncts += list(goal.args) if goal.is_and() else [goal]
    return [g for g in conjuncts if not evaluate(g, state).bool_constant_value()]


def _listed(nodes: list[Any], what: str, spelled: dict[str, str]) -> str:
    """``precondition (Holding r b) is false``, or ``goals (a) and (b) are false``."""
    shown = [_pddl(n, spelled) for n in nodes]
    if len(shown) == 1:
        return f"{what} {shown[0]} is false"
    return f"{what}s {', '.join(shown[:-1])} and {shown[-1]} are false"


def _pddl(node: Any, spelled: dict[str, str]) -> str:
    """A unified-planning expression as PDDL, its names spelled as the files spell them
    (unified-planning lower-cases them): ``(Holding rob b0)``."""
    if node.is_fluent_exp():
        names = [node.fluent().name, *(str(a) for a in node.args)]
        return "(" + " ".join(spelled.get(n, n) for n in names) + ")"
    return str(node)


def _spelling(*texts: str) -> dict[str, str]:
    """Each name of ``texts`` in lower case -> as it is first written."""
    spelled: dict[str, str] = {}
    for text in texts:
        for name in re.findall(r"[A-Za-z][\w-]*", text):
            spelled.setdefault(name.lower(), name)
    return spelled


def _steps(n: int) -> str:
    return f"{n} step{'' if n == 1 else 's'}"
