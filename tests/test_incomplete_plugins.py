"""A plugin class that leaves abstract members undefined is broken, and said to be: ``apl
plugins`` lists it as BROKEN with the members it lacks and exits 2, and using it names the
members, not "rejected its options: Can't instantiate abstract class"."""

from __future__ import annotations

from pathlib import Path

import pytest
from reliability_support import apl_here, one_line_error

from apl.registry import PluginError, Registry

#: two drop-in domains, each with only some of the members its base class requires:
#: ``half`` lacks four of apl.domain.Domain's, ``halfbullet`` the two PyBulletDomain adds
HALF_DOMAINS = """
from apl.domain import Domain
from apl.domains.pybullet_world.domain import PyBulletDomain
from apl.registry import plugin


class Vocabulary:
    horizon = 2
    types = ()
    predicates = ()
    controllers = ()


@plugin("domains", "half")
class Half(Vocabulary, Domain):
    name = "half"

    def simulate(self, state, action):
        return state.copy()


@plugin("domains", "halfbullet")
class HalfBullet(Vocabulary, PyBulletDomain):
    name = "halfbullet"

    def sample_task(self, split, rng):
        raise NotImplementedError

    def expert_interpretation(self):
        return {}

    def reference_operators(self):
        return []
"""

MISSING = (
    "domain plugin 'half' (Half) leaves abstract members undefined: demonstrate, "
    "expert_interpretation, reference_operators, sample_task (required by apl.domain.Domain)"
)


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    (tmp_path / "half.py").write_text(HALF_DOMAINS)
    return tmp_path


def test_apl_plugins_shows_the_incomplete_domain_as_broken_with_its_missing_members(
    folder: Path,
) -> None:
    result = apl_here("plugins", "--plugins", folder)
    assert result.returncode == 2
    (listed,) = [line for line in result.stdout.splitlines() if line.startswith("  half ")]
    assert listed.endswith(f"BROKEN: {MISSING}")
    assert f"apl: error: {MISSING}" in result.stderr.splitlines()
    assert "  pickplace1d     built-in" in result.stdout.splitlines()  # the rest still listed


def test_using_the_incomplete_domain_names_its_missing_members(folder: Path) -> None:
    result = apl_here("plan", "--oracle", "--domain", "half", "--plugins", folder, "--tasks", "1")
    assert one_line_error(result) == f"apl: error: {MISSING}"


def test_the_missing_hooks_of_a_pybullet_domain_name_its_base(folder: Path) -> None:
    registry = Registry.discover(plugin_dirs=[folder], use_env=False)
    with pytest.raises(PluginError) as caught:
        registry.create("domains", "halfbullet")
    assert str(caught.value) == (
        "domain plugin 'halfbullet' (HalfBullet) leaves abstract members undefined: "
        "demonstration, make_world "
        "(required by apl.domains.pybullet_world.domain.PyBulletDomain)"
    )
    assert registry.check_all("domains")["halfbullet"] == str(caught.value)
