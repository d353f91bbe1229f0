"""A run's ``[domain_options]`` reach its domain, and an older build's run folder keeps the
domain it was made with."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from reliability_support import fast_config, learn_in_process

from apl.config import LEGACY_DOMAIN_OPTIONS
from apl.loop import build, read_config
from apl.registry import PluginError, Registry
from apl.results import ResultsError, add


def test_domain_options_reach_the_domain(tmp_path: Path) -> None:
    registry = Registry.discover(use_env=False)
    parts = build(
        fast_config(domain="two_rooms", domain_options={"dial": "moving"}), registry, tmp_path
    )
    try:
        assert parts.domain.moving_dial  # type: ignore[attr-defined]
    finally:
        parts.domain.close()
    with pytest.raises(PluginError, match="domain plugin 'pickplace1d' rejected its options"):
        build(fast_config(domain_options={"dial": "moving"}), registry, tmp_path)


@pytest.mark.parametrize("domain", ["two_rooms", "blocks", "pickplace1d"])
def test_an_older_builds_run_reads_with_the_domain_it_was_made_with(
    tmp_path: Path, domain: str
) -> None:
    data = fast_config(domain=domain).to_json()
    del data["domain_options"]
    (tmp_path / "config.json").write_text(json.dumps(data))
    assert dict(read_config(tmp_path).domain_options) == LEGACY_DOMAIN_OPTIONS.get(domain, {})
    data["domain_options"] = {}
    (tmp_path / "config.json").write_text(json.dumps(data))
    assert dict(read_config(tmp_path).domain_options) == {}


def test_results_add_refuses_a_seed_made_with_other_domain_options(tmp_path: Path) -> None:
    first, second = tmp_path / "s0", tmp_path / "s1"
    learn_in_process(first, seed=0)
    learn_in_process(second, seed=1)
    results = tmp_path / "results"
    cell = add(first, results)
    config = cell / "config.json"
    config.write_text(json.dumps({**json.loads(config.read_text()), "domain_options": {"a": 1}}))
    with pytest.raises(ResultsError, match=r"was made with domain options \{'a': 1\}"):
        add(second, results)
    shutil.rmtree(cell)
    assert add(second, results).name == "seed1"
