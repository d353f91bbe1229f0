"""The paper's claims, each with a verdict computed from the runs that are there.

summary.md lists the claims of the paper's section 5 and appendix and says, for each,
whether these runs bear it out, so that whoever reports only adds prose. A verdict is a
rule on per-seed numbers, stated with it:

* *tasks solved at the end*: each run's tasks solved at the comparison's range, the last
  transitions count every run of both conditions reaches (a run's value at x is its last
  evaluation at or before x, as in the curves);
* *tasks solved over the range*: each run's mean of that step function over [0, end], the
  area under its learning curve per transition, which is what "more sample-efficient"
  compares;
* *higher* / *lower*: Welch's t-test on the per-seed values, two-sided, p < 0.05;
  *no difference* otherwise. With fewer than 2 seeds on a side there is no test: the
  verdict is "not enough data", with the means shown as a provisional reading.

A claim over several domains holds when it holds in each; a domain whose cells are not
there makes the verdict "not enough data", naming the cells.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

from apl.report.curves import step_values
from apl.report.runs import RunData

DOMAINS = ("pickplace1d", "two_rooms", "blocks")
#: p below which a difference counts
ALPHA = 0.05
#: "far lower query cost": at most this share of Ask All's
FAR_LOWER = 0.5
#: "poor": at most this share of the tasks solved at the end
POOR = 0.2
#: "nearly solved": at least this share of the tasks
NEARLY = 0.9

Groups = Mapping[tuple[str, str], Sequence[RunData]]


@dataclass(frozen=True)
class Verdict:
    """A claim, its verdict (holds, does not hold, partly, not enough data), and why."""

    claim: str
    verdict: str
    details: tuple[str, ...]

    def markdown(self) -> str:
        lines = [f"### {self.claim}\n", f"**Verdict: {self.verdict}.**\n"]
        lines += [f"- {d}" for d in self.details]
        return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class Outcome:
    """One domain's part of a claim: True, False, or None (no test: too few seeds)."""

    holds: bool | None
    text: str
    #: why there is no test, where ``holds`` is None
    lack: str = "fewer than 2 seeds"


def end_of(runs: Sequence[RunData]) -> float:
    """The last transitions count every one of ``runs`` reaches."""
    return min(float(r.metrics[-1]["transitions"]) for r in runs)


def value_at(run: RunData, metric: str, x: float) -> float:
    xs, ys = run.series(metric)
    return float(step_values(xs, ys, np.array([x]))[0])


def area(run: RunData, metric: str, end: float) -> float:
    """The mean of the run's step function over [0, end] (its value at 0 when end is 0)."""
    xs, ys = run.series(metric)
    if end <= 0:
        return value_at(run, metric, 0.0)
    points = np.unique(np.concatenate([[0.0], xs[xs < end], [end]]))
    values = step_values(xs, ys, points[:-1])
    return float(np.nansum(values * np.diff(points)) / end)


def paired(
    groups: Groups, d: str, a: str, b: str, value: Callable[[RunData, float], float]
) -> tuple[list[float], list[float], float]:
    """``value(run, end)`` of each seed of conditions a and b in domain d, and ``end``: the
    last transitions count every one of those runs reaches."""
    end = min(end_of(groups[(d, a)]), end_of(groups[(d, b)]))
    return [value(r, end) for r in groups[(d, a)]], [value(r, end) for r in groups[(d, b)]], end


def solved_at_end(run: RunData, end: float) -> float:
    return value_at(run, "solved", end)


def solved_over_range(run: RunData, end: float) -> float:
    return area(run, "solved", end)


def cost_at_end(run: RunData, end: float) -> float:
    return value_at(run, "query_cost", end)


def compare(a: Sequence[float], b: Sequence[float]) -> tuple[str | None, float]:
    """("higher" | "lower" | "no difference", p) for a against b; (None, nan) untested."""
    if len(a) < 2 or len(b) < 2:
        return None, float("nan")
    if np.std(a) == 0 and np.std(b) == 0:  # the t statistic is undefined; the data is not
        p = 1.0 if np.mean(a) == np.mean(b) else 0.0
    else:
        with warnings.catch_warnings():  # near-equal values: scipy warns, the p is still right
            warnings.simplefilter("ignore", RuntimeWarning)
            p = float(stats.ttest_ind(a, b, equal_var=False).pvalue)
    if p >= ALPHA:
        return "no difference", p
    return ("higher" if np.mean(a) > np.mean(b) else "lower"), p


def _mean(values: Sequence[float]) -> str:
    return f"{np.mean(values):.1f} ({len(values)} seed{'s' if len(values) != 1 else ''})"


def _p(p: float) -> str:
    return "" if np.isnan(p) else f", p = {p:.3g}"


def _judge(
    claim: str,
    groups: Groups,
    domains: Sequence[str],
    needs: Sequence[str],
    rule: Callable[[str], Outcome],
) -> Verdict:
    """Apply ``rule`` in each domain whose ``needs`` conditions are all there."""
    lacking = [f"{d}/{c}" for d in domains for c in needs if not groups.get((d, c))]
    outcomes = {d: rule(d) for d in domains if all(groups.get((d, c)) for c in needs)}
    details = [f"{d}: {o.text}" for d, o in outcomes.items()]
    untested = [f"{o.lack} in {d}" for d, o in outcomes.items() if o.holds is None]
    if lacking or untested:
        why = []
        if lacking:
            why.append(f"cells missing {', '.join(lacking)}")
        if untested:
            why.append(", ".join(untested))
        return Verdict(claim, f"not enough data: {'; '.join(why)}", tuple(details))
    held = [d for d, o in outcomes.items() if o.holds]
    if len(held) == len(outcomes):
        verdict = "holds"
    elif not held:
        verdict = "does not hold"
    else:
        verdict = f"holds in {', '.join(held)} only"
    return Verdict(claim, verdict, tuple(details))


def verdicts(groups: Groups) -> list[Verdict]:
    """Every claim of the paper this report can check, in the paper's order."""
    domains = DOMAINS  # the paper's claims are about its three domains

    def runs(d: str, c: str) -> Sequence[RunData]:
        return groups[(d, c)]

    def tasks(d: str) -> int:
        return int(runs(d, "main")[0].final["tasks"])

    def beats(other: str, want: str = "higher") -> Callable[[str], Outcome]:
        def rule(d: str) -> Outcome:
            a, b, end = paired(groups, d, "main", other, solved_over_range)
            result, p = compare(a, b)
            text = (
                f"tasks solved over 0-{end:g} transitions, main {_mean(a)} vs {other} "
                f"{_mean(b)}: {result or 'untested'}{_p(p)}"
            )
            return Outcome(None if result is None else result == want, text)

        return rule

    def as_many_cheaper(d: str) -> Outcome:
        a, b, end = paired(groups, d, "main", "ask-all", solved_at_end)
        result, p = compare(a, b)
        qa, qb, _ = paired(groups, d, "main", "ask-all", cost_at_end)
        share = np.mean(qa) / np.mean(qb) if np.mean(qb) > 0 else float("nan")
        cheap = bool(share <= FAR_LOWER)
        text = (
            f"solved at {end:g} transitions, main {_mean(a)} vs ask-all {_mean(b)}: "
            f"{result or 'untested'}{_p(p)}; query cost {np.mean(qa):.0f} vs {np.mean(qb):.0f} "
            f"({100 * share:.0f}% of ask-all's; far lower means <= {100 * FAR_LOWER:.0f}%)"
        )
        holds = None if result is None else (result != "lower" and cheap)
        return Outcome(holds, text)

    def no_actions(d: str) -> Outcome:
        a = [float(r.final["solved"]) for r in runs(d, "main")]
        b = [float(r.final["solved"]) for r in runs(d, "no-actions")]
        result, p = compare(a, b)
        text = (
            f"final tasks solved, main {_mean(a)} vs no-actions {_mean(b)}: "
            f"{result or 'untested'}{_p(p)}"
        )
        return Outcome(None if result is None else result == "higher", text)

    def random_and_none(d: str) -> Outcome:
        first, second = beats("random-actions")(d), no_actions(d)
        if first.holds is None or second.holds is None:
            holds = None
        else:
            holds = first.holds and second.holds
        return Outcome(holds, f"{first.text}; {second.text}")

    def glib(d: str) -> Outcome:
        return beats("glib", "no difference" if d == "two_rooms" else "higher")(d)

    def ask_none(d: str) -> Outcome:
        a, b, end = paired(groups, d, "ask-none", "main", solved_at_end)
        share = np.mean(a) / tasks(d)
        text = (
            f"solved at {end:g} transitions, ask-none {_mean(a)} of {tasks(d)} "
            f"({100 * share:.0f}%; poor means <= {100 * POOR:.0f}%), main {_mean(b)}"
        )
        return Outcome(None if len(a) < 2 else bool(share <= POOR), text)

    def judicious(d: str) -> Outcome:
        first = beats("ask-randomly")(d)
        qa, qb, end = paired(groups, d, "main", "ask-randomly", cost_at_end)
        share = np.mean(qb) / np.mean(qa) if np.mean(qa) > 0 else float("nan")
        text = (
            f"{first.text}; query cost at {end:g} transitions, main {np.mean(qa):.0f} vs "
            f"ask-randomly {np.mean(qb):.0f} (ask-randomly asks {100 * share:.0f}% of main's; "
            "the paper set its rate to about match main's)"
        )
        return Outcome(first.holds, text)

    def nearly_solved(d: str) -> Outcome:
        mine = [r for r in runs(d, "main") if r.final["episode"] >= 50]
        if not mine:
            return Outcome(None, "no main run has reached episode 50", "no run to episode 50")
        at50 = [float([m for m in r.metrics if m["episode"] <= 50][-1]["solved"]) for r in mine]
        share = np.mean(at50) / tasks(d)
        text = (
            f"main at episode 50: {_mean(at50)} of {tasks(d)} solved ({100 * share:.0f}%; "
            f"nearly solved means >= {100 * NEARLY:.0f}%)"
        )
        return Outcome(None if len(at50) < 2 else bool(share >= NEARLY), text)

    return [
        _judge(
            "Main solves as many tasks as Ask All at a far lower query cost",
            groups, domains, ("main", "ask-all"), as_many_cheaper,
        ),
        _judge(
            "Main beats Random Actions and No Actions",
            groups, domains, ("main", "random-actions", "no-actions"), random_and_none,
        ),
        _judge(
            "Main beats GLIB in PickPlace1D and Blocks and matches it in Two Rooms",
            groups, domains, ("main", "glib"), glib,
        ),
        _judge("Ask None is poor", groups, domains, ("main", "ask-none"), ask_none),
        _judge(
            "Main beats Ask Randomly: it selects its queries judiciously",
            groups, domains, ("main", "ask-randomly"), judicious,
        ),
        _judge(
            "The ensemble beats the single MLP (Main against Main with an MLP)",
            groups, domains, ("main", "main (mlp)"), beats("main (mlp)"),
        ),
        _judge(
            "PickPlace1D is nearly solved by episode 50",
            groups, ("pickplace1d",), ("main",), nearly_solved,
        ),
    ]  # fmt: skip


#: the report's names of apl's beyond-the-paper conditions (apl.report.runs.condition)
HYBRID = "main (hybrid explorer)"
NOISE_LEVELS = (0.1, 0.2)


def beyond_paper(groups: Groups) -> list[Verdict]:
    """apl's answers to the two open problems the paper names, judged by the
    same rules: the hybrid explorer against lookahead (``main``) and GLIB in the two
    domains where GLIB is competitive, and BALD queries against entropy under label
    noise in PickPlace1D."""

    def hybrid(d: str) -> Outcome:
        parts, tested = [], []
        for other in ("main", "glib"):
            a, b, end = paired(groups, d, HYBRID, other, solved_over_range)
            result, p = compare(a, b)
            tested.append(result)
            parts.append(f"hybrid {_mean(a)} vs {other} {_mean(b)}: {result or 'untested'}{_p(p)}")
        text = f"tasks solved over 0-{end:g} transitions, " + "; ".join(parts)
        holds = None if None in tested else all(r != "lower" for r in tested)
        return Outcome(holds, text)

    # each noise level is a case of its own, its two policies the conditions compared
    cases: dict[tuple[str, str], Sequence[RunData]] = {}
    for noise in NOISE_LEVELS:
        case = f"pickplace1d (label noise {noise:g})"
        for policy, name in (
            ("entropy", f"main (label noise {noise:g})"),
            ("bald", f"main (bald queries, label noise {noise:g})"),
        ):
            if ("pickplace1d", name) in groups:
                cases[(case, policy)] = groups[("pickplace1d", name)]

    def bald(case: str) -> Outcome:
        solved_b, solved_e, end = paired(cases, case, "bald", "entropy", solved_at_end)
        cost_b, cost_e, _ = paired(cases, case, "bald", "entropy", cost_at_end)
        solved, p_solved = compare(solved_b, solved_e)
        cost, p_cost = compare(cost_b, cost_e)
        text = (
            f"at {end:g} transitions, solved: bald {_mean(solved_b)} vs entropy "
            f"{_mean(solved_e)}: {solved or 'untested'}{_p(p_solved)}; query cost: bald "
            f"{_mean(cost_b)} vs entropy {_mean(cost_e)}: {cost or 'untested'}{_p(p_cost)}"
        )
        if solved is None or cost is None:
            return Outcome(None, text)
        fewer = cost == "lower" and solved != "lower"
        more = solved == "higher" and cost != "higher"
        return Outcome(fewer or more, text)

    return [
        _judge(
            "The hybrid explorer is at least as good as the better of lookahead and GLIB",
            groups, ("two_rooms", "blocks"), (HYBRID, "main", "glib"), hybrid,
        ),
        _judge(
            "Under label noise, BALD asks fewer queries for the same tasks solved, "
            "or solves more for the same queries",
            cases, [f"pickplace1d (label noise {n:g})" for n in NOISE_LEVELS],
            ("entropy", "bald"), bald,
        ),
    ]  # fmt: skip


RULES = f"""How verdicts are computed (apl/report/claims.py): *tasks solved at the end* is
each seed's tasks solved at the last transitions count every run of the compared
conditions reaches; *tasks solved over 0-N transitions* is each seed's mean of its
learning curve over that range (the area under it per transition). *Higher* and *lower*
are Welch's t-test on the per-seed values, p < {ALPHA}; a claim needs at least 2 seeds per
cell to be tested. "Far lower query cost" is at most {100 * FAR_LOWER:.0f}% of Ask All's,
"poor" at most {100 * POOR:.0f}% of the tasks, "nearly solved" at least {100 * NEARLY:.0f}%.
Beyond the paper, "at least as good as the better" is neither comparison lower, and BALD's
claim holds where its query cost is lower with solved not lower, or its solved higher
with query cost not higher, both at the end.
"""
