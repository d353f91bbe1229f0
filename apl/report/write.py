"""``write_report``: every figure and table of the paper's experiments from run directories.

What is drawn depends on what runs are there; each section of ``summary.md`` says what it
shows or which runs it would need. Conditions are defined in :mod:`apl.report.runs`, the
averaging in :mod:`apl.report.curves`.

* ``main_results``: tasks solved and cumulative query cost against transitions, every
  approach in the paper's setup (the paper's Figure 3, ``fig:main_results``), each
  domain over the range every approach reaches, bands clipped, seeds in the legend;
* ``query_percentages``: Table 1, from the ``main`` runs;
* ``failures``: tasks solved, execution and planning failures as stacked bars at a few
  budgets (appendix);
* ``ensemble_ablation``: ``main`` with each classifier that was run (appendix);
* ``noisy_transitions``, ``noisy_labels``: ``main`` against ``main`` with noise (appendix);
* ``noisy_labels_query_policies``, ``explorers``: beyond the paper, ``main`` with another
  query policy under label noise (``bald``), and with another explorer (``hybrid``)
  against ``main`` and ``glib``;
* ``covers``: Figure 4 (``fig:exploration_over_time``) from one ``main`` run's snapshots;
* ``runs.csv``: every run's last evaluation, its evaluations' time (``eval_s``) and its
  elapsed time (``elapsed_s``: the loop's, or a results cell's summary.json ``wall_s``,
  :mod:`apl.results`).

summary.md opens with the paper's claims, each with a verdict computed from the runs
(:mod:`apl.report.claims`), and ends with every cell's wall time.

The folder is apl's own (:mod:`apl.owned`): a new or empty one is marked as a report folder
before anything is written, and one an earlier build wrote is known by its summary.md's
first line; any other folder holding files is refused, so no file of the user's is
overwritten, and only the report's own files are ever deleted from it.
"""

from __future__ import annotations

import csv
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from apl.owned import Kind, claim, refuse_links
from apl.report import claims, covers, plots, tables
from apl.report.curves import Curve, curve, step_values, t_interval, write_csv
from apl.report.runs import RunData, condition_order, load_runs
from apl.results import eval_seconds
from apl.runfiles import check_regular, read_object, seconds

#: the paper's order of domains; others follow alphabetically
DOMAIN_ORDER = ("pickplace1d", "two_rooms", "blocks")
MAIN_METRICS = (("solved", "tasks solved"), ("query_cost", "cumulative query cost"))
OUTCOME_METRICS = ("solved", "execution_failures", "planning_failures")
#: the failure bars' budgets, as shares of the range every approach of a domain reaches
BUDGET_SHARES = (0.0, 0.25, 0.5, 1.0)
FINAL_KEYS = ("transitions", "solved", "tasks", "query_cost", "planning_failures",
              "execution_failures")  # fmt: skip


#: the report's summary, and how its first line starts
SUMMARY = "summary.md"
_HEADING = b"# Report on "


def _legacy_report(folder: Path) -> bool:
    """A report folder written before the marker: its summary.md starts as a report's."""
    path = folder / SUMMARY
    if path.is_symlink() or not path.is_file():
        return False
    with path.open("rb") as handle:
        return handle.read(len(_HEADING)) == _HEADING


#: a report folder, the ``--out`` of ``apl report``
REPORT = Kind("report", "--out", _legacy_report)


class ReportError(ValueError):
    """Nothing to report on; the message says where it looked."""


@dataclass
class Report:
    """What was written: the summary and every other file, in order; each figure in
    each of ``formats`` (:data:`apl.report.plots.FORMATS`)."""

    out: Path
    summary: Path | None = None
    files: list[Path] = field(default_factory=list)
    formats: tuple[str, ...] = plots.FORMATS[:1]

    def figure(self, fig: Figure, name: str, title: str) -> str:
        """Save ``fig`` as ``name`` in every format; the markdown that shows it: the PNG
        (or the SVG) as an image, and a link to each other format."""
        self.files += plots.save(fig, self.out / name, self.formats)
        inline = next((f for f in ("png", "svg") if f in self.formats), None)
        links = [f"[{f.upper()}]({name}.{f})" for f in self.formats if f != inline]
        image = [f"![{title}]({name}.{inline})"] if inline else []
        also = [("Also as " if image else f"{title}: ") + ", ".join(links)] if links else []
        return "\n\n".join(image + also) + "\n\n"


def _domain_order(domain: str) -> tuple[int, str]:
    known = list(DOMAIN_ORDER)
    return (known.index(domain) if domain in known else len(known), domain)


def write_report(
    paths: Sequence[Path],
    out: Path,
    formats: Sequence[str] = plots.FORMATS[:1],
    per_seed: bool = False,
) -> Report:
    """Read every run under ``paths`` and write the figures (in each of ``formats``), CSVs
    and summary.md to ``out``; ``per_seed`` draws each seed's line instead of the bands."""
    runs = load_runs(paths)
    if not runs:
        where = ", ".join(str(p) for p in paths)
        raise ReportError(f"no run directories (config.json and metrics.jsonl) under {where}")
    claim(out, REPORT)
    refuse_links(out, [out / name for name in (*WRITTEN, SUMMARY)])
    report = Report(out, formats=tuple(formats))
    groups: dict[tuple[str, str], list[RunData]] = {}
    for r in runs:
        groups.setdefault((r.domain, r.condition), []).append(r)
    conditions = sorted({c for _, c in groups}, key=condition_order)
    colour = plots.colours(conditions)
    tasks = {r.final["tasks"] for r in runs}
    top = {m: float(max(tasks)) for m in OUTCOME_METRICS}
    curves: dict[plots.CurveKey, Curve] = {
        (d, c, m): curve(members, m, upper=top.get(m))
        for (d, c), members in groups.items()
        for m, _ in MAIN_METRICS
    }
    md = [f"# Report on {_plural(len(runs), 'run')}\n", _runs_table(groups)]
    md.append("## The paper's claims\n")
    md += [v.markdown() for v in claims.verdicts(groups)]
    md.append("## Beyond the paper: its two open problems\n")
    md += [v.markdown() for v in claims.beyond_paper(groups)]
    md.append(claims.RULES)
    solved = f"tasks solved (of {min(tasks)})" if len(tasks) == 1 else "tasks solved"
    main_metrics = (("solved", solved), MAIN_METRICS[1])

    def figure(name: str, title: str, base: Sequence[str], others: dict[str, list[str]]) -> str:
        """Draw ``base`` against each group of ``others`` (title -> conditions), in the
        domains that have any of ``others`` (of ``base``, where there are no others)."""
        columns = plots.panels(base, others)
        conds = list(dict.fromkeys(c for p in columns for c in p.conditions))
        among = {c for group in others.values() for c in group} or set(base)
        domains = sorted({d for d, c in groups if c in among}, key=_domain_order)
        fig = plots.curve_figure(curves, domains, columns, main_metrics, colour, title, top,
                                 per_seed)  # fmt: skip
        image = report.figure(fig, name, title)
        chosen = [curves[(d, c, m)] for d in domains for c in conds for m, _ in main_metrics
                  if (d, c, m) in curves]  # fmt: skip
        write_csv(out / f"{name}.csv", chosen)
        report.files.append(out / f"{name}.csv")
        ends = {d: plots.common_range([c for c in chosen if c.domain == d]) for d in domains}
        note = (
            "Each domain is drawn over the transitions every line reaches with all its "
            "seeds (in its title); the CSV holds every point, `n` the seeds that reach it. "
            "Bands are clipped to what the metric can be. Query cost is read where the runs "
            "logged it, at their evaluations: a run evaluated every k episodes rises in "
            "steps of k episodes.\n\n"
        )
        return f"{image}{note}Data: [{name}.csv]({name}.csv)\n\n" + _finals(chosen, ends)

    paper = [c for c in conditions if " (" not in c]
    md.append("## Main results\n")
    base = [c for c in paper if c == "main"]
    md.append(figure("main_results", "Main results", base, _against(base, paper)) if paper else
              "No run in the paper's setup (ensemble classifier, no noise).\n")  # fmt: skip
    md.append("## Query percentages per predicate (main)\n")
    md.append(_query_table(runs, out, report))
    md.append("## Failure analysis\n")
    md.append(_failures(groups, paper, curves, colour, float(max(tasks)), report) if paper else
              "No run in the paper's setup.\n")  # fmt: skip
    for v in _VARIANTS:
        md.append(f"## {v.title}\n")
        variants = sorted({r.condition for r in runs if v.wanted(r)}, key=condition_order)
        base = [c for c in v.base if c in conditions]
        if variants and "main" in base:
            md.append(figure(v.name, v.title, base, _variant_panels(v, runs, variants)))
        else:
            md.append(f"Not in these runs: it needs `main` runs and {v.hint}.\n")
    md.append("## Covers over time (the paper's Figure 4)\n")
    md.append(_covers(runs, out, report))
    md.append(_runs_csv(runs, out, report))
    md.append(_wall_times(groups))
    md.append(_METHOD)
    report.summary = out / SUMMARY
    report.summary.write_text("\n".join(md))
    _remove_stale(out, report)
    return report


def _remove_stale(out: Path, report: Report) -> None:
    """Delete the figures and tables an earlier report left in ``out`` that this one did
    not write (a variant whose runs are gone, say): left there, summary.md would not link
    them but a reader of the folder would take them for current. Other files (a README)
    are not touched."""
    written = {p.name for p in report.files}
    for name in WRITTEN:
        if name not in written:
            (out / name).unlink(missing_ok=True)


def _main_with(
    r: RunData,
    classifier: bool = False,
    labels: bool = False,
    transitions: bool = False,
    explorer: bool = False,
    queries: bool | None = False,
    operators: bool = False,
) -> bool:
    """A ``main`` run that departs from the paper's setup in exactly the named settings
    (``queries=None``: with or without its own query policy; ``operators``: in one or both
    of apl's operator filter and effect checks)."""
    named = {
        "classifier": classifier,
        "label noise": labels,
        "transition noise": transitions,
        "explorer": explorer,
        "query policy": queries,
    }
    either = {setting for setting, on in named.items() if on is None}
    departed = {setting for setting, _ in r.config.departures()} - either
    wanted = {setting for setting, on in named.items() if on}
    checked = departed & _OPERATOR_SETTINGS
    return (
        r.config.approach == "main"
        and departed - _OPERATOR_SETTINGS == wanted
        and bool(checked) == operators
    )


#: apl's own departures in operator learning (beyond the paper)
_OPERATOR_SETTINGS = frozenset({"operator share", "effect checks"})


@dataclass(frozen=True)
class _Variant:
    """A figure of variants drawn against base conditions of the paper's setup."""

    name: str
    title: str
    wanted: Callable[[RunData], bool]
    hint: str  # what runs it needs, for the line written when there are none
    base: tuple[str, ...] = ("main",)
    #: the panel a variant run is drawn in (its title), where not one per condition
    panel: Callable[[RunData], str] | None = None


_VARIANTS = (
    _Variant(
        "ensemble_ablation",
        "Ensemble ablation",
        lambda r: _main_with(r, classifier=True),
        "`main` runs with another classifier (`apl sweep --approaches main --classifier mlp`)",
    ),
    _Variant(
        "noisy_transitions",
        "Noisy transitions",
        lambda r: _main_with(r, transitions=True),
        "`main` runs with `--transition-noise 0.015`",
    ),
    _Variant(
        "noisy_labels",
        "Noisy labels",
        lambda r: _main_with(r, labels=True),
        "`main` runs with `--label-noise 0.05`",
    ),
    _Variant(
        "noisy_labels_query_policies",
        "Query policies under label noise (beyond the paper)",
        lambda r: _main_with(r, labels=True, queries=None),
        "`main` runs with `--label-noise`, with and without `--query-policy bald`",
        panel=lambda r: f"label noise {r.config.label_noise:g}",
    ),
    _Variant(
        "explorers",
        "Explorers (beyond the paper)",
        lambda r: _main_with(r, explorer=True),
        "`main` runs with another explorer (`apl sweep --approaches main --explorer hybrid`)",
        base=("main", "glib"),
    ),
    _Variant(
        "operator_learning",
        "Operator filters and effect checks (beyond the paper)",
        lambda r: _main_with(r, operators=True),
        "`main` runs with `min_operator_share` or `effect_checks` set (`apl sweep --config`)",
    ),
)


def _against(base: Sequence[str], others: Sequence[str]) -> dict[str, list[str]]:
    """A panel (title -> conditions) for each of ``others`` not in ``base``."""
    return {f"vs {c}" if base else c: [c] for c in others if c not in base}


def _variant_panels(
    v: _Variant, runs: Sequence[RunData], variants: Sequence[str]
) -> dict[str, list[str]]:
    """The panels of ``v``'s figure: a panel per variant, or per :attr:`_Variant.panel`."""
    if v.panel is None:
        return _against(v.base, variants)
    titles = {r.condition: v.panel(r) for r in runs if r.condition in variants}
    grouped: dict[str, list[str]] = {}
    for cond in variants:
        grouped.setdefault(titles[cond], []).append(cond)
    return grouped


#: every file a report may write; one this report did not write is an older report's
_FIGURES = ("main_results", "failures", *(v.name for v in _VARIANTS), "covers")
WRITTEN = (
    *(f"{stem}.{ext}" for stem in _FIGURES for ext in (*plots.FORMATS, "csv")),
    "query_percentages.csv",
    "query_percentages.md",
    "runs.csv",
)


def _runs_table(groups: dict[tuple[str, str], list[RunData]]) -> str:
    """Each condition's runs and seeds, and the domain options they were made with: a
    condition made on another version of its domain (an older build's run reads as the
    options that give that domain, ``apl.config.LEGACY_DOMAIN_OPTIONS``) is compared with
    the others across two domains, which the table lets a reader see."""
    lines = ["| domain | condition | runs | seeds | domain options |", "|---|---|---:|---|---|"]
    for (d, c), members in sorted(
        groups.items(), key=lambda kv: (_domain_order(kv[0][0]), condition_order(kv[0][1]))
    ):
        seeds = ", ".join(str(s) for s in sorted(r.config.seed for r in members))
        options = sorted({_options_text(r.config.domain_options) for r in members})
        lines.append(f"| {d} | {c} | {len(members)} | {seeds} | {'; '.join(options)} |")
    note = (
        "\nDomain options: the `[domain_options]` a run was made with (– for the domain's "
        "defaults). Conditions of one domain with different options ran on different "
        "versions of it (docs/deviations.md lists the cells made before a default changed).\n"
    )
    return "\n".join(lines) + "\n" + note


def _options_text(options: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(options.items())) or "–"


def shown(path: Path) -> str:
    """A run's path relative to the working directory where it is under it (a committed
    report says ``results/pickplace1d/main/seed0``, not one machine's absolute path)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _finals(chosen: Sequence[Curve], ends: dict[str, float | None]) -> str:
    """Each curve's value at the end of its domain's common range (its own last point for
    a one-point condition), as mean [clipped 95% band] over n runs."""
    lines = ["| domain | condition | metric | at transitions | n | mean [95% band] |",
             "|---|---|---|---:|---:|---|"]  # fmt: skip
    for c in chosen:
        end = ends.get(c.domain)
        i = len(c.x) - 1 if c.single_point or end is None else c.at(end)
        x = c.x[i] if c.single_point or end is None else end  # the step function holds
        band = "" if c.n[i] < 2 else f" [{c.low[i]:.1f}, {c.high[i]:.1f}]"
        lines.append(
            f"| {c.domain} | {c.condition} | {c.metric} | {x:g} | {int(c.n[i])} "
            f"| {c.mean[i]:.1f}{band} |"
        )
    return "\n".join(lines) + "\n"


def _failures(
    groups: dict[tuple[str, str], list[RunData]],
    conds: Sequence[str],
    curves: dict[plots.CurveKey, Curve],
    colour: dict[str, str],
    tasks: float,
    report: Report,
) -> str:
    """Stacked bars of solved / execution / planning failures at a few budgets per domain.

    The budgets are 0, a quarter, half and all of the range every approach of the domain
    reaches (:func:`plots.common_range`), so the k-th bar of every condition is at the same
    budget; a condition whose runs do not all reach a budget (No Actions past 0) has no
    bar there.
    """
    domains = sorted({d for d, c in groups if c in conds}, key=_domain_order)
    bars: dict[str, list[plots.BarGroup]] = {}
    rows: list[list[Any]] = []
    for d in domains:
        end = plots.common_range([curves[(d, c, "solved")] for c in conds if (d, c) in groups])
        budgets = sorted({float(round(s * (end or 0.0))) for s in BUDGET_SHARES})
        for c in conds:
            members = groups.get((d, c))
            if not members:
                continue
            reached: list[tuple[float, dict[str, float]]] = []
            for budget in budgets:
                at = np.array([budget])
                values = {
                    m: np.array([step_values(*r.series(m), at)[0] for r in members])
                    for m in OUTCOME_METRICS
                }
                if any(np.isnan(v).any() for v in values.values()):
                    continue  # not every run reaches this budget
                means: dict[str, float] = {}
                for metric, column in values.items():
                    mean, low, high, _n = t_interval(column[:, None])
                    means[metric] = float(mean[0])
                    rows.append([d, c, f"{budget:g}", len(members), metric, mean[0],
                                 max(low[0], 0.0), min(high[0], tasks)])  # fmt: skip
                reached.append((budget, means))
            label = f"{c} ({_plural(len(members), 'seed')})"
            bars.setdefault(d, []).append(plots.BarGroup(c, label, tuple(reached)))
    fig = plots.failure_figure(bars, colour, tasks, "Failure analysis")
    image = report.figure(fig, "failures", "Failure analysis")
    path = report.out / "failures.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["domain", "condition", "transitions", "seeds", "outcome", "mean",
                         "low", "high"])  # fmt: skip
        for row in rows:
            writer.writerow([*row[:5], *(_num(v) for v in row[5:])])
    report.files.append(path)
    return (
        "Each evaluation task ends solved, in an execution failure (a plan was found but "
        "did not reach the goal: a wrong goal predicate) or in a planning failure (no plan "
        "within the budget); bars are means over the seeds in brackets, at 0, a quarter, half "
        "and all of the transitions every approach reaches (under each bar), the tasks "
        "solved in the condition's colour.\n\n"
        f"{image}Data: [failures.csv](failures.csv)\n"
    )


def _num(value: float) -> str:
    return "nan" if np.isnan(value) else f"{value:.6g}"


def _cell_summary(run: RunData) -> dict[str, Any]:
    """A results cell's summary.json (:mod:`apl.results`); empty for a plain run folder."""
    path = run.path / "summary.json"
    if not check_regular(path):
        return {}
    data = read_object(path, "a results cell's summary")
    if data.get("wall_s") is not None:
        seconds(data["wall_s"], str(path), "wall_s")
    return data


def _eval_s(run: RunData) -> float:
    """The run's evaluations' time, summed (:func:`apl.results.eval_seconds`: each line's
    ``eval_s``, or ``wall_s``, the name older metrics.jsonl files give the evaluation's
    time, not the run's)."""
    return sum(eval_seconds(m) for m in run.metrics)


def _elapsed_s(run: RunData) -> float | None:
    """The run's elapsed time: the loop's ``elapsed_s`` where it writes one, else the
    results cell's summary.json; None for a plain run folder without either."""
    if run.final.get("elapsed_s") is not None:
        return float(run.final["elapsed_s"])
    wall = _cell_summary(run).get("wall_s")
    return None if wall is None else float(wall)


def _wall_times(groups: dict[tuple[str, str], list[RunData]]) -> str:
    """Every cell's wall time (minutes), seeds in order, and the evaluations' share."""
    lines = [
        "## Wall time of every cell\n",
        "Minutes per seed that the run took from start to end (the loop's `elapsed_s`, or "
        "a results cell's summary.json); `?` where neither is there. In brackets, the "
        "minutes its evaluations took, summed (each metrics line's `eval_s`; `wall_s` in "
        "metrics written before the loop named it `eval_s`).\n",
        "| domain | condition | transitions | seed: elapsed min (evaluation min) |",
        "|---|---|---:|---|",
    ]
    for (d, c), members in sorted(
        groups.items(), key=lambda kv: (_domain_order(kv[0][0]), condition_order(kv[0][1]))
    ):
        cells = []
        for r in sorted(members, key=lambda r: r.config.seed):
            wall = _elapsed_s(r)
            shown = "?" if wall is None else f"{wall / 60:.1f}"
            cells.append(f"{r.config.seed}: {shown} ({_eval_s(r) / 60:.1f})")
        ends = sorted({int(r.final["transitions"]) for r in members})
        lines.append(f"| {d} | {c} | {', '.join(map(str, ends))} | {'; '.join(cells)} |")
    return "\n".join(lines) + "\n"


def _query_table(runs: Sequence[RunData], out: Path, report: Report) -> str:
    main = [r for r in runs if r.condition == "main"]
    if not main:
        return "No `main` runs in the paper's setup.\n"
    domains = sorted({r.domain for r in main}, key=_domain_order)
    rows = tables.query_rows(main, domains)
    text = tables.markdown(rows)
    tables.write_csv(out / "query_percentages.csv", rows)
    (out / "query_percentages.md").write_text(text)
    report.files += [out / "query_percentages.csv", out / "query_percentages.md"]
    note = "Share of the `main` runs' queries asking about each predicate: the mean over "
    note += "runs (seeds) ± the half-width of its 95% t-interval (the paper's Table 1); – where "
    note += "the domain has no such predicate. The CSV also has the share pooled over runs.\n\n"
    return note + text + "\nData: [query_percentages.csv](query_percentages.csv)\n"


def _covers(runs: Sequence[RunData], out: Path, report: Report) -> str:
    candidates = sorted(
        (r for r in runs if r.condition == "main" and covers.snapshot_files(r)),
        key=lambda r: (_domain_order(r.domain), r.config.seed),
    )
    if not candidates:
        return "No `main` run with snapshots of a pose predicate (PickPlace1D's Covers).\n"
    run = candidates[0]
    predicate, files = next(iter(covers.snapshot_files(run).items()))
    image = report.figure(covers.figure(run, files), "covers", "Covers")
    covers.write_csv(out / "covers.csv", covers.rows(run, files))
    report.files.append(out / "covers.csv")
    return (
        f"`{predicate}` in {run.domain}, run `{shown(run.path)}`: expert, classifier mean and "
        "entropy over the (pose, pose) plane; green and red dots are atoms labelled true "
        f"and false so far.\n\n{image}"
        "Data per snapshot (agreement with the expert on the grid, mean entropy, share of "
        "the grid above the query threshold α): [covers.csv](covers.csv)\n"
    )


def _runs_csv(runs: Sequence[RunData], out: Path, report: Report) -> str:
    path = out / "runs.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["run", "domain", "condition", "seed", "evaluations", *FINAL_KEYS,
                         "eval_s", "elapsed_s", "commit"])  # fmt: skip
        for r in sorted(runs, key=lambda r: (_domain_order(r.domain), r.condition, r.config.seed)):
            wall = _elapsed_s(r)
            writer.writerow([shown(r.path), r.domain, r.condition, r.config.seed, len(r.metrics),
                             *(r.final[k] for k in FINAL_KEYS), f"{_eval_s(r):.1f}",
                             "" if wall is None else f"{wall:.1f}",
                             _cell_summary(r).get("commit") or ""])  # fmt: skip
    report.files.append(path)
    return "## Runs\n\nEvery run's last evaluation: [runs.csv](runs.csv)\n"


_METHOD = """## How the curves are made

A condition is an approach plus any departure from the paper's setup in classifier,
label noise or transition noise; its runs (seeds) are averaged. Each run's metric is a
step function of transitions (at x, its last evaluation at or before x); the curves are
read on the union of all the runs' evaluation points, and past a run's last evaluation
the run no longer counts (the CSVs' `n`). Bands are 95% t-confidence intervals,
mean ± t(0.975, n-1)·s/√n, clipped to what the metric can be (0 to the number of tasks for
tasks solved, at least 0 for query cost). In each domain the lines are drawn over the
transitions every line reaches with all its seeds, the same range for every approach;
the legend gives each line's seeds. A condition that takes no transitions (No Actions) is
one point. Query cost, like every metric, is known only at evaluations (metrics.jsonl has a
line per evaluation), so between two it holds the earlier value.
"""
