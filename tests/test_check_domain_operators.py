"""check_domain runs the reference operators: a domain whose operators or samplers do not
do what its demonstrations do, or cannot solve its tasks, fails, naming the operator and
the argument that failed.

The domains are copies of docs/writing-a-domain.md's worked example (built from the page,
tests/domain_guide.py), each with one reference operator wrong, and PickPlace1D.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from types import ModuleType

import numpy as np
import pytest
from domain_guide import code_blocks, load_module, section, write_plugin

from apl.domain import Domain
from apl.domains.pickplace1d import PickPlace1D
from apl.operators import Operator
from apl.structs import Array, Object, State
from apl.testing import check_domain


@pytest.fixture(scope="module")
def lights(tmp_path_factory: pytest.TempPathFactory) -> ModuleType:
    return load_module(write_plugin(tmp_path_factory.mktemp("guide")))


def _with_operators(module: ModuleType, operators: list[Operator]) -> Domain:
    """The worked example's domain with ``operators`` as its reference operators."""

    class Altered(module.Lights):  # type: ignore[name-defined]
        def reference_operators(self) -> list[Operator]:
            return operators

    domain: Domain = Altered()
    return domain


def _failure(domain: Domain) -> str:
    with pytest.raises(AssertionError) as caught:
        check_domain(domain)
    return str(caught.value)


def test_the_worked_example_passes(lights: ModuleType) -> None:
    check_domain(lights.Lights())


def test_a_move_that_drives_to_the_lamp_it_starts_from_fails_naming_move_to(
    lights: ModuleType,
) -> None:
    def to_the_start(state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
        _robot, start, _to = objects
        return np.array([state.get(start, "x")])

    wrong = lights.MOVE_TO.with_sampler(to_the_start)
    message = _failure(_with_operators(lights, [wrong, lights.TOGGLE_ON, lights.TOGGLE_OFF]))
    assert message.startswith("check_domain[operators]: lights: ")
    assert "the sampler of MoveTo" in message and "At(?robot, ?to)" in message
    (shown,) = code_blocks(section("Check it"), "text")  # the page quotes this failure
    assert message == shown.strip()


def test_a_toggle_that_needs_no_robot_fails_the_oracle_naming_it(lights: ModuleType) -> None:
    anywhere = dataclasses.replace(
        lights.TOGGLE_ON, preconditions=frozenset({lights.OFF.lifted(lights._LAMP)})
    )
    message = _failure(_with_operators(lights, [lights.MOVE_TO, anywhere, lights.TOGGLE_OFF]))
    assert message.startswith("check_domain[oracle]: lights: the reference operators do not solve")
    assert "could not refine ToggleOn(rob, " in message


def test_a_demonstrated_step_no_operator_explains_names_the_nearest(lights: ModuleType) -> None:
    message = _failure(_with_operators(lights, [lights.MOVE_TO, lights.TOGGLE_ON]))
    assert message.startswith("check_domain[operators]: lights: step ")
    assert "follows no reference operator; the nearest, ToggleOn(rob, " in message
    assert "its precondition Off(?lamp) = Off(" in message


def test_a_controller_no_operator_uses_is_named(lights: ModuleType) -> None:
    message = _failure(_with_operators(lights, [lights.MOVE_TO]))
    assert "no reference operator uses controller Toggle" in message


class _PlaceCoversNothing(PickPlace1D):
    """PickPlace1D whose Place does not say that the block covers the target."""

    def reference_operators(self) -> list[Operator]:
        pick, place = super().reference_operators()
        adds = frozenset(a for a in place.add_effects if a.predicate.name != "Covers")
        return [pick, dataclasses.replace(place, add_effects=adds)]


def test_an_effect_the_operator_leaves_out_is_named() -> None:
    message = _failure(_PlaceCoversNothing())
    assert message.startswith("check_domain[operators]: pickplace1d: step ")
    assert "the nearest, Place(rob, " in message and "the step also made Covers(" in message


def test_the_oracle_task_count_is_checked() -> None:
    with pytest.raises(ValueError, match=r"oracle_tasks must lie in \[0, n_tasks = 2\], got 3"):
        check_domain(PickPlace1D(), n_tasks=2, oracle_tasks=3)


class _NoHorizon(PickPlace1D):
    """PickPlace1D with no horizon, as a class that sets none is seen: None."""

    horizon = None


def test_a_missing_horizon_is_named() -> None:
    message = _failure(_NoHorizon())
    assert message == (
        "check_domain[interface]: pickplace1d: needs a class attribute horizon, "
        "a positive int, not None"
    )
