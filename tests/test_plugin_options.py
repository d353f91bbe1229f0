"""Plugin options a run gives or refuses: the config's ``[explorer_options]`` and
``[query_policy_options]`` tables reach the explorer and the query policy (built-in or
dropped in), are refused in one line naming the plugin, the key and the keys it takes
before any run folder is made, are recorded in config.json and name the run's results
cell; and transition noise goes only to a domain that takes it."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from reliability_support import apl_here, fast_toml, metrics, one_line_error

from apl.config import LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.explore.explorers import Hybrid, Lookahead
from apl.explore.query import AskRandomly, BaldQuery, EntropyQuery
from apl.io import is_folder_name
from apl.loop import build, build_run
from apl.registry import Registry
from apl.results import cell_name
from apl.testing import check_query_policy

ROOT = Path(__file__).parents[1]
REGISTRY = Registry.discover(use_env=False)
#: wide enough that no help line is wrapped
WIDE = {"COLUMNS": "400", "TERMINAL_WIDTH": "400"}


# -- transition noise -----------------------------------------------------------------------


def test_transition_noise_for_a_domain_without_it_is_refused_before_any_folder(
    tmp_path: Path,
) -> None:
    run = tmp_path / "run"
    noisy = ("--transition-noise", "0.1")
    error = one_line_error(apl_here("learn", "--domain", "blocks", *noisy, "--out", run))
    assert "domain 'blocks' has no transition noise" in error and "pickplace1d" in error, error
    assert not run.exists()
    sweep = tmp_path / "sweep"
    cells = ("--domains", "pickplace1d,blocks", "--approaches", "main", "--seeds", "0")
    error = one_line_error(apl_here("sweep", *cells, *noisy, "--out", sweep))
    assert "domain 'blocks' has no transition noise" in error, error
    assert not sweep.exists()
    noisy_domain = build(LearnConfig(transition_noise=0.1), REGISTRY, tmp_path).domain
    assert isinstance(noisy_domain, PickPlace1D) and noisy_domain.transition_noise == 0.1


# -- the built-ins' options -----------------------------------------------------------------


def test_the_option_tables_reach_the_built_ins(tmp_path: Path) -> None:
    config = LearnConfig(
        explorer_options={"max_trajs": 7, "max_resamples": 3},
        query_policy_options={"alpha": 0.2},
    )
    parts = build(config, REGISTRY, tmp_path)
    explorer, policy = parts.explorer, parts.query_policy
    assert isinstance(explorer, Lookahead) and isinstance(policy, EntropyQuery)
    assert (explorer.max_trajs, explorer.max_horizon, explorer.max_resamples) == (7, 2, 3)
    assert policy.alpha == 0.2
    hybrid = build(
        LearnConfig(explorer="hybrid", explorer_options={"n_goals": 4, "max_horizon": 3}),
        REGISTRY,
        tmp_path,
    ).explorer
    assert isinstance(hybrid, Hybrid)
    assert (hybrid.glib.n_goals, hybrid.lookahead.max_horizon) == (4, 3)
    assert hybrid.lookahead.max_trajs == LearnConfig.max_trajs  # the key's, where not given
    randomly = LearnConfig(approach="ask-randomly", query_policy_options={"p": 0.5})
    asks = build(randomly, REGISTRY, tmp_path).query_policy
    assert isinstance(asks, AskRandomly) and asks.p == 0.5
    bald = LearnConfig(query_policy="bald", query_policy_options={"alpha": 0.3})
    disagreement = build(bald, REGISTRY, tmp_path).query_policy
    assert isinstance(disagreement, BaldQuery) and disagreement.alpha == 0.3


@pytest.mark.parametrize(
    ("flags", "table", "expected"),
    [
        ((), "[query_policy_options]\nalfa = 0.1",
         "query policy plugin 'entropy' takes no option 'alfa' (did you mean 'alpha'? it takes "
         "alpha)"),
        ((), "[explorer_options]\nmax_traj = 5",
         "explorer plugin 'lookahead' takes no option 'max_traj' (did you mean 'max_trajs'? it "
         "takes max_horizon, max_resamples, max_trajs)"),
        (("--explorer", "random"), "[explorer_options]\np = 0.5",
         "explorer plugin 'random' takes no option 'p' (it takes none)"),
        ((), "[explorer_options]\ncontext = 1", "explorer plugin 'lookahead' takes no option "
         "'context'"),
        ((), "[explorer_options]\nmax_trajs = 0",
         "explorer plugin 'lookahead': max_trajs must be an integer >= 1, got 0"),
        ((), "[query_policy_options]\nalpha = 0.9",
         "query policy plugin 'entropy': alpha must lie in (0, ln 2"),
        (("--approach", "ask-randomly"), "[query_policy_options]\np = 1.5",
         "query policy plugin 'random': p must lie in [0, 1]"),
    ],
)  # fmt: skip
def test_an_option_a_plugin_does_not_take_is_one_line_before_any_folder(
    tmp_path: Path, flags: tuple[str, ...], table: str, expected: str
) -> None:
    config = tmp_path / "run.toml"
    config.write_text(f"demos = 2\n\n{table}\n")
    run = tmp_path / "run"
    error = one_line_error(apl_here("learn", *flags, "--config", config, "--out", run))
    assert expected in error, error
    assert not run.exists()


def test_options_name_their_results_cell() -> None:
    assert cell_name(LearnConfig()) == "main"
    margin = LearnConfig(query_policy_options={"margin": 0.05, "cap": 2})
    assert cell_name(margin) == "main-query-policy-options-cap-2-margin-0.05"
    trajs = LearnConfig(explorer_options={"max_trajs": 50})
    assert cell_name(trajs) == "main-explorer-options-max_trajs-50"
    assert ("explorer options", "max_trajs-50") in trajs.departures()
    odd = LearnConfig(explorer_options={"mode": "a b/../c", "on": True})
    assert is_folder_name(cell_name(odd)), cell_name(odd)


def test_learn_help_names_the_option_tables() -> None:
    text = apl_here("learn", "-h", env=WIDE).stdout
    assert "explorer_options" in text and "query_policy_options" in text


# -- a drop-in policy with options, from docs/plugins.md ------------------------------------


def documented_margin() -> str:
    """The query policy with options that docs/plugins.md gives as its example."""
    text = (ROOT / "docs" / "plugins.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    (block,) = [b for b in blocks if '@apl.registry.plugin("query_policies", "margin")' in b]
    return str(block)


def test_the_documented_margin_policy_takes_its_options_from_toml(tmp_path: Path) -> None:
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "margin.py").write_text(documented_margin())
    registry = Registry.discover([folder], use_env=False)
    check_query_policy(registry.load("query_policies", "margin"), options={"cap": 2})

    toml = fast_toml(tmp_path, extra="\n[query_policy_options]\nmargin = 0.5\ncap = 2\n")
    run = tmp_path / "run"
    result = apl_here(
        "learn", "--plugins", folder, "--query-policy", "margin", "--config", toml,
        "--transitions", "6", "--tasks", "1", "--out", run, "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    stored = json.loads((run / "config.json").read_text())
    assert stored["query_policy_options"] == {"margin": 0.5, "cap": 2}
    last = metrics(run)[-1]
    # at most two atoms a state: PickPlace1D's episodes are 3 actions, 4 states
    assert 0 < last["query_cost"] <= 2 * 4 * last["episode"]
    _, parts = build_run(run, registry)  # as --resume builds it
    assert getattr(parts.query_policy, "cap", None) == 2

    toml.write_text(toml.read_text().replace("cap = 2", "cpa = 2"))
    error = one_line_error(
        apl_here("learn", "--plugins", folder, "--query-policy", "margin", "--config", toml,
                 "--out", tmp_path / "bad")
    )  # fmt: skip
    assert "query policy plugin 'margin' takes no option 'cpa' (did you mean 'cap'?" in error
    assert not (tmp_path / "bad").exists()
