"""``apl report``: curve alignment and bands, the tables, snapshots, and every figure.

The runs here are written by hand (config.json, metrics.jsonl, learned/domain.pddl) so that
every condition the report knows appears, at evaluation points that differ between seeds,
and the expected numbers can be computed independently of apl.report. The report of a
real sweep is checked in tests/test_sweep.py.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from scipy import stats

from apl.config import LearnConfig
from apl.domains.pickplace1d import PickPlace1D
from apl.domains.pickplace1d import expert as pp_expert
from apl.domains.pickplace1d.world import BLOCKS, COVERS, TARGETS, sample_state
from apl.learning.classifier import classifier_factory
from apl.learning.dataset import AtomDataset, train_classifiers
from apl.learning.models import Models
from apl.owned import MARKER
from apl.registry import Registry
from apl.report import ReportError, plots, write_report
from apl.report.curves import Curve, step_values, t_interval
from apl.report.runs import condition, find_runs
from apl.snapshots import save_snapshot, scheduled

PREDICATES = {"pickplace1d": ("Covers", "Holding", "HandEmpty"), "blocks": ("On", "Clear")}
TASKS = 10


def write_run(root: Path, domain: str, approach: str, seed: int, **config: Any) -> Path:
    """A run directory with evaluations at seed-dependent transition counts."""
    cfg = LearnConfig(domain=domain, approach=approach, seed=seed, eval_tasks=TASKS, **config)
    run = root / domain / f"{condition(cfg).replace(' ', '_')}" / f"seed{seed}"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps(cfg.to_json()))
    preds = PREDICATES[domain]
    (run / "learned").mkdir()
    (run / "learned" / "domain.pddl").write_text(
        "(define (domain d)\n  (:predicates\n"
        + "".join(f"    ({p} ?x0 - t)\n" for p in preds)
        + "  )\n)\n"
    )
    points = [0] if approach == "no-actions" else list(range(0, 31, 3 + seed % 2))
    lines, cost = [], 0
    for i, t in enumerate(points):
        slower = 2 * (approach != "main") + 3 * (cfg.classifier == "mlp")
        solved = min(TASKS, t // (4 + seed + slower) + seed)
        step = 0 if t == 0 else (2 + (seed + i) % 3) * (4 if approach == "ask-all" else 1)
        cost += step
        per = {p: 0 for p in preds}
        for k in range(cost):
            per[preds[(k * 7 + seed) % len(preds)]] += 1  # uneven split across predicates
        failures = TASKS - solved
        lines.append({
            "episode": i, "transitions": t, "query_cost": cost,
            "queries_per_predicate": {p: n for p, n in per.items() if n},
            "labelled_atoms": cost + 6, "operators": 3, "tasks": TASKS, "solved": solved,
            "planning_failures": failures - failures // 3,
            "execution_failures": failures // 3, "wall_s": 0.1,
        })  # fmt: skip
    (run / "metrics.jsonl").write_text("".join(json.dumps(m) + "\n" for m in lines))
    return run


@pytest.fixture(scope="module")
def runs_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("runs")
    for seed in (0, 1, 2):
        for approach in ("main", "ask-all", "no-actions"):
            write_run(root, "pickplace1d", approach, seed)
        write_run(root, "pickplace1d", "main", seed, classifier="mlp")
        write_run(root, "pickplace1d", "main", seed, label_noise=0.05)
        write_run(root, "pickplace1d", "main", seed, transition_noise=0.015)
        write_run(root, "pickplace1d", "main", seed, label_noise=0.05, query_policy="bald")
    for seed in (0, 1):
        write_run(root, "blocks", "main", seed)
        write_run(root, "blocks", "ask-all", seed)
        write_run(root, "blocks", "main", seed, explorer="hybrid")
        write_run(root, "blocks", "main", seed, min_operator_share=0.05)
        write_run(root, "blocks", "main", seed, effect_checks=3)
    (root / "not-a-run").mkdir()
    (root / "not-a-run" / "metrics.jsonl").write_text("")  # no config.json: ignored
    return root


@pytest.fixture(scope="module")
def report_dir(runs_root: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("report")
    write_report([runs_root], out)
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


def metrics_of(run: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines()]


def test_step_values_hold_the_last_evaluation_and_stop_at_the_run_end() -> None:
    x, y = np.array([0.0, 3.0, 6.0]), np.array([1.0, 2.0, 3.0])
    got = step_values(x, y, np.array([0.0, 1.0, 3.0, 5.0, 6.0, 7.0]))
    assert got[:5].tolist() == [1, 1, 2, 2, 3] and math.isnan(got[5])
    # No Actions: every evaluation at 0 transitions; the point is the last one
    assert step_values(np.zeros(3), np.array([1.0, 2.0, 5.0]), np.array([0.0])).tolist() == [5]


def test_t_interval_matches_the_t_distribution() -> None:
    mean, low, high, n = t_interval(np.array([[1.0, 2.0, 7.0], [3.0, 4.0, np.nan]]))
    assert mean.tolist() == [2.0, 3.0, 7.0] and n.tolist() == [2, 2, 1]
    half = 12.706204736174705 * math.sqrt(2) / math.sqrt(2)  # t(0.975, 1) * s / sqrt(n)
    assert high[0] - mean[0] == pytest.approx(half) and mean[1] - low[1] == pytest.approx(half)
    assert math.isnan(low[2]) and math.isnan(high[2])  # one run: no band


def test_conditions_name_departures_from_the_paper_setup() -> None:
    assert condition(LearnConfig()) == "main"
    assert condition(LearnConfig(approach="glib", classifier="mlp")) == "glib (mlp)"
    assert condition(LearnConfig(label_noise=0.05)) == "main (label noise 0.05)"
    assert condition(LearnConfig(transition_noise=0.015)) == "main (transition noise 0.015)"
    bald = LearnConfig(query_policy="bald", label_noise=0.1)
    assert condition(bald) == "main (bald queries, label noise 0.1)"
    assert condition(LearnConfig(explorer="hybrid")) == "main (hybrid explorer)"
    assert condition(LearnConfig(explorer="lookahead")) == "main"  # the approach's own


def test_report_needs_runs(tmp_path: Path) -> None:
    with pytest.raises(ReportError, match="no run directories"):
        write_report([tmp_path], tmp_path / "out")
    with pytest.raises(FileNotFoundError):
        find_runs([tmp_path / "missing"])


def test_the_runs_table_shows_a_condition_made_on_an_older_domain(tmp_path: Path) -> None:
    """A cell an older build made (its config.json has no domain options) reads as the
    domain it was made with, and the runs table says so beside today's cells."""
    root = tmp_path / "runs"
    write_run(root, "blocks", "main", 0)
    older = write_run(root, "blocks", "ask-all", 0)
    data = json.loads((older / "config.json").read_text())
    del data["domain_options"]
    (older / "config.json").write_text(json.dumps(data))
    write_report([root], tmp_path / "out")
    rows = (tmp_path / "out" / "summary.md").read_text().splitlines()
    assert "| blocks | main | 1 | 0 | – |" in rows
    assert "| blocks | ask-all | 1 | 0 | fingers=metres |" in rows


def test_report_writes_every_figure_and_table(runs_root: Path, report_dir: Path) -> None:
    out = report_dir
    names = {p.name for p in out.iterdir()} - {"summary.md", MARKER}
    for figure in ("main_results", "failures", "ensemble_ablation", "noisy_transitions",
                   "noisy_labels", "noisy_labels_query_policies", "explorers",
                   "operator_learning"):  # fmt: skip
        assert {f"{figure}.png", f"{figure}.csv"} <= names
        assert (out / f"{figure}.png").stat().st_size > 10_000
    assert {"query_percentages.csv", "query_percentages.md", "runs.csv"} <= names
    summary = (out / "summary.md").read_text()
    for name in names:
        assert f"({name})" in summary or name == "query_percentages.md"
    assert "No `main` run with snapshots" in summary  # these hand-written runs have none
    assert len(read_csv(out / "runs.csv")) == len(find_runs([runs_root])) == 31


def test_curve_csv_holds_the_seed_means_of_the_metrics(runs_root: Path, report_dir: Path) -> None:
    out = report_dir
    rows = read_csv(out / "main_results.csv")
    conditions = {(r["domain"], r["condition"]) for r in rows}
    assert ("pickplace1d", "main (mlp)") not in conditions  # variants have their own figures
    assert {("pickplace1d", "no-actions"), ("blocks", "ask-all")} <= conditions
    checked = clipped = 0
    for row in rows:
        runs = sorted((runs_root / row["domain"] / row["condition"]).glob("seed*"))
        x = float(row["transitions"])
        values = []
        for run in runs:  # the step function, written out: the last evaluation at or before x
            lines = metrics_of(run)
            if x <= lines[-1]["transitions"]:
                values.append([m for m in lines if m["transitions"] <= x][-1][row["metric"]])
        assert int(row["n"]) == len(values)
        assert int(row["seeds"]) == len(runs)
        assert float(row["mean"]) == pytest.approx(np.mean(values), rel=1e-5)
        if len(values) > 1:
            half = stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1)
            half /= math.sqrt(len(values))
            top = TASKS if row["metric"] == "solved" else math.inf  # the band is clipped
            high, low = min(np.mean(values) + half, top), max(np.mean(values) - half, 0.0)
            assert float(row["high"]) == pytest.approx(high, rel=1e-5, abs=1e-9)
            assert float(row["low"]) == pytest.approx(low, rel=1e-5, abs=1e-9)
            clipped += float(row["high"]) == TASKS or float(row["low"]) == 0.0
        checked += 1
    assert checked > 50 and clipped > 5
    noisy = read_csv(out / "noisy_labels.csv")
    assert {r["condition"] for r in noisy} == {"main", "main (label noise 0.05)"}
    policies = {r["condition"] for r in read_csv(out / "noisy_labels_query_policies.csv")}
    assert policies == {"main", "main (label noise 0.05)", "main (bald queries, label noise 0.05)"}
    explorers = {(r["domain"], r["condition"]) for r in read_csv(out / "explorers.csv")}
    assert explorers == {("blocks", "main"), ("blocks", "main (hybrid explorer)")}
    operators = {(r["domain"], r["condition"]) for r in read_csv(out / "operator_learning.csv")}
    assert operators == {
        ("blocks", "main"),
        ("blocks", "main (operator share 0.05)"),
        ("blocks", "main (effect checks 3)"),
    }
    no_actions = [r for r in rows if r["condition"] == "no-actions" and r["metric"] == "solved"]
    assert [r["transitions"] for r in no_actions] == ["0"]  # one point


@pytest.mark.parametrize("n_domains", [1, 3])
def test_a_curve_figures_legend_is_below_its_panels_clear_of_the_title(n_domains: int) -> None:
    # a one-domain figure's legend, at the right, once ran over the figure's title
    domains = ["pickplace1d", "two_rooms", "blocks"][:n_domains]
    conditions = ["main", "main (bald queries, label noise 0.1)", "ask-randomly", "glib"]
    x = np.array([0.0, 10.0, 20.0])
    curves = {
        (d, c, m): Curve(d, c, m, x, x, x - 1, x + 1, np.full(3, 2.0), 2, np.stack([x, x]))
        for d in domains
        for c in conditions
        for m in ("solved", "query_cost")
    }
    fig = plots.curve_figure(
        curves, domains, plots.panels(conditions, {}),
        (("solved", "solved"), ("query_cost", "cost")), plots.colours(conditions),
        "A long title over the whole figure (beyond the paper)",
    )  # fmt: skip
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    legend = fig.legends[0].get_window_extent(renderer)
    (title,) = [t for t in fig.texts if t.get_text() == fig.get_suptitle()]
    assert not legend.overlaps(title.get_window_extent(renderer))
    panels = [ax.get_tightbbox(renderer) for ax in fig.axes]
    assert all(box is not None and legend.y1 <= box.y0 for box in panels)
    whole = fig.bbox
    assert whole.x0 <= legend.x0 and legend.x1 <= whole.x1 and whole.y0 <= legend.y0
    assert len(fig.legends[0].get_texts()) == len(conditions)


def test_query_table_pools_the_main_runs(runs_root: Path, report_dir: Path) -> None:
    out = report_dir
    rows = read_csv(out / "query_percentages.csv")
    for domain, preds in PREDICATES.items():
        finals = [metrics_of(r)[-1] for r in (runs_root / domain / "main").glob("seed*")]
        total = sum(f["query_cost"] for f in finals)
        for pred in preds:
            (row,) = [r for r in rows if r["domain"] == domain and r["predicate"] == pred]
            queries = sum(f["queries_per_predicate"].get(pred, 0) for f in finals)
            assert int(row["queries"]) == queries
            assert float(row["percent"]) == pytest.approx(100 * queries / total, abs=0.01)
            shares = [
                100 * f["queries_per_predicate"].get(pred, 0) / f["query_cost"] for f in finals
            ]
            assert float(row["mean"]) == pytest.approx(np.mean(shares), abs=0.01)
            half = stats.t.ppf(0.975, len(shares) - 1) * np.std(shares, ddof=1) / len(shares) ** 0.5
            assert float(row["ci95"]) == pytest.approx(half, abs=0.01)
    table = (out / "query_percentages.md").read_text()
    assert table.splitlines()[0] == "| domain (runs) | Covers | Holding | HandEmpty | On | Clear |"
    assert "| blocks (2) | – | – | – |" in table


def test_snapshots_follow_the_schedule_and_hold_the_grid(tmp_path: Path) -> None:
    assert [e for e in range(0, 1001) if scheduled(e)] == [
        0, 1, 2, 5, 10, 20, 50, 100, 200, 500, 1000,
    ]  # fmt: skip
    rng = np.random.default_rng(0)
    dataset = AtomDataset()
    for _ in range(30):
        state = sample_state(rng)
        atom = COVERS(BLOCKS[0], TARGETS[int(rng.integers(2))])
        dataset.add(state, atom, pp_expert.covers(state, atom.objects))
    dataset.add(state, COVERS(BLOCKS[0], TARGETS[0]), True)  # both classes present
    knn = "sklearn:sklearn.neighbors.KNeighborsClassifier"
    factory = classifier_factory(Registry.discover(), knn)
    models = Models((COVERS,), train_classifiers(dataset, [COVERS], factory, 0), (), dataset)
    domain = PickPlace1D()
    for episode in (0, 1, 3, 5):
        save_snapshot(tmp_path, episode, models, domain)
    files = sorted(p.name for p in (tmp_path / "snapshots").iterdir())
    assert files == ["Covers_ep0000.npz", "Covers_ep0001.npz", "Covers_ep0005.npz"]
    with np.load(tmp_path / "snapshots" / "Covers_ep0005.npz", allow_pickle=False) as snap:
        X, y = dataset.xy(COVERS)
        block, target = COVERS.types
        pose_b, pose_t = block.feature_index("pose"), block.dim + target.feature_index("pose")
        assert snap["points"].tolist() == X[:, [pose_b, pose_t]].tolist()
        assert snap["labels"].tolist() == y.tolist()
        width_b = X[0, block.feature_index("width")]
        width_t = X[0, block.dim + target.feature_index("width")]
        i, j = 20, 25  # the expert's grid at (block pose x[j], target pose y[i])
        b, t = snap["x"][j], snap["y"][i]
        expected = b - width_b / 2 <= t - width_t / 2 and b + width_b / 2 >= t + width_t / 2
        assert snap["expert"][i, j] == expected
        assert snap["expert"].any() and not snap["expert"].all()
        assert snap["mean"].shape == snap["entropy"].shape == snap["expert"].shape
        assert snap["entropy"].min() >= 0.0 and snap["entropy"].max() <= math.log(2) + 1e-6


def _final_run(
    domain: str, solved: float, cost: float, seed: int, approach: str = "main", **config: Any
) -> Any:
    """A RunData evaluated at 0, 50 and 100 transitions, at solved / cost from 50 on."""
    from apl.report.runs import RunData

    metrics = tuple(
        {"episode": e, "transitions": t, "solved": s, "query_cost": q, "tasks": 50}
        for e, t, s, q in ((0, 0, 0.0, 0.0), (15, 50, solved, cost), (30, 100, solved, cost))
    )
    cfg = LearnConfig(domain=domain, approach=approach, seed=seed, **config)
    return RunData(Path(f"{domain}-{seed}"), cfg, metrics)


def test_main_beats_ask_randomly_where_its_seeds_solve_more_over_the_range() -> None:
    """The paper's "Main is selecting its queries judiciously": Main's learning curve above
    Ask Randomly's by Welch's test, in each domain; the detail says how the query costs
    compare, since the paper meant them to be about equal."""
    from apl.report.claims import verdicts

    groups: dict[tuple[str, str], list[Any]] = {}
    for seed, jitter in enumerate((-1.0, 0.0, 1.0)):
        for domain, by_main, by_random in (
            ("pickplace1d", 45, 20),
            ("two_rooms", 45, 44),
            ("blocks", 45, 2),
        ):
            for approach, solved, cost in (
                ("main", by_main, 800),
                ("ask-randomly", by_random, 200),
            ):
                run = _final_run(domain, solved + jitter, cost, seed, approach=approach)
                groups.setdefault((domain, run.condition), []).append(run)
    judged = {v.claim: v for v in verdicts(groups)}
    claim = judged["Main beats Ask Randomly: it selects its queries judiciously"]
    assert claim.verdict == "holds in pickplace1d, blocks only"
    assert "ask-randomly asks 25% of main's" in claim.details[0]
    del groups[("blocks", "ask-randomly")]
    claim = {v.claim: v for v in verdicts(groups)}[claim.claim]
    assert claim.verdict == "not enough data: cells missing blocks/ask-randomly"


def test_the_beyond_paper_claims_follow_their_rules() -> None:
    """The hybrid must be lower than neither lookahead nor GLIB; BALD must cost less for as
    many tasks solved, or solve more for no more queries; each judged per domain or noise
    level, Welch's test on the seeds."""
    from apl.report.claims import beyond_paper

    runs = []
    for seed, jitter in enumerate((-1.0, 0.0, 1.0)):
        for domain, by_hybrid, by_lookahead, by_glib in (
            ("two_rooms", 45, 45, 30),
            ("blocks", 20, 45, 45),
        ):
            runs += [
                _final_run(domain, by_hybrid + jitter, 900, seed, explorer="hybrid"),
                _final_run(domain, by_lookahead + jitter, 900, seed),
                _final_run(domain, by_glib + jitter, 900, seed, approach="glib"),
            ]
        for noise, bald_solved in ((0.1, 40), (0.2, 20)):  # bald cheaper at both, worse at 0.2
            runs += [
                _final_run("pickplace1d", 40 + jitter, 900 + 10 * jitter, seed, label_noise=noise),
                _final_run(
                    "pickplace1d", bald_solved + jitter, 600 + 10 * jitter, seed,
                    label_noise=noise, query_policy="bald",
                ),
            ]  # fmt: skip
    groups: dict[tuple[str, str], list[Any]] = {}
    for r in runs:
        groups.setdefault((r.domain, r.condition), []).append(r)
    hybrid, bald = beyond_paper(groups)
    assert hybrid.verdict == "holds in two_rooms only"
    assert "hybrid 10.0 (3 seeds) vs glib 22.5 (3 seeds): lower" in hybrid.details[1]
    assert bald.verdict == "holds in pickplace1d (label noise 0.1) only"
    del groups[("pickplace1d", "main (bald queries, label noise 0.2)")]
    assert beyond_paper(groups)[1].verdict == (
        "not enough data: cells missing pickplace1d (label noise 0.2)/bald"
    )
