"""``apl learn``'s progress lines: each says the episode, the transitions of the budget, the
time taken and left, the query cost and the solved figure of the latest evaluation with
its episode, as metrics.jsonl has them; the final evaluation gets a line of its own; a
terminal gets a bar before each line, a log the lines alone."""

from __future__ import annotations

import io
import json
import re
from pathlib import Path

import pytest
from reliability_support import apl, fast_toml

from apl.cli.common import ProgressLines
from apl.cli.learn import clock_time

EPISODE_LINE = re.compile(
    r"pickplace1d main: episode (?P<episode>\d+)/(?P<episodes>\d+), "
    r"transitions (?P<transitions>\d+)/30, (?P<elapsed>\d+:\d\d) elapsed, "
    r"ETA (?P<eta>\d+:\d\d), query cost (?P<cost>\d+) \(\+(?P<added>\d+)\), "
    r"solved (?P<solved>\d+)/(?P<tasks>\d+) at episode (?P<evaluated>\d+)"
)
FINAL_LINE = re.compile(
    r"pickplace1d main: final evaluation: solved (?P<solved>\d+)/(?P<tasks>\d+) at episode "
    r"(?P<evaluated>\d+); episode (?P<episode>\d+)/\d+, transitions (?P<transitions>\d+)/30, "
    r"query cost (?P<cost>\d+), \d+:\d\d elapsed"
)


def test_each_line_says_what_metrics_jsonl_says_and_the_final_evaluation_is_a_line(
    tmp_path: Path,
) -> None:
    """A log (stderr not a terminal) gets one line per episode, without a bar, then the
    final evaluation's; every figure of a line is the one metrics.jsonl has for it."""
    out = tmp_path / "run"
    result = apl("learn", "--domain", "pickplace1d", "--transitions", "30", "--eval-every", "5",
                 "--tasks", "3", "--config", fast_toml(tmp_path), "--out", out)  # fmt: skip
    assert result.returncode == 0, result.stderr[-2000:]
    assert "\r" not in result.stderr and "[#" not in result.stderr
    lines = result.stderr.strip().splitlines()
    matches = [EPISODE_LINE.fullmatch(line) for line in lines[:-1]]
    assert matches and all(matches), lines
    final = FINAL_LINE.fullmatch(lines[-1])
    assert final is not None, lines[-1]
    metrics = [json.loads(line) for line in (out / "metrics.jsonl").read_text().splitlines()]
    evaluations = {m["episode"]: m for m in metrics}
    # the (transitions, query cost) of every episode, as the metrics lines record them
    costs = {(m["transitions"], m["query_cost"]) for m in metrics}
    costs |= {(t, q) for m in metrics for t, q in m.get("query_cost_between", [])}
    previous_cost = 0
    for number, match in enumerate(m for m in matches if m is not None):
        episode, transitions, cost = (int(match[k]) for k in ("episode", "transitions", "cost"))
        assert episode == number + 1 and int(match["episodes"]) == 10
        assert (transitions, cost) in costs
        assert int(match["added"]) == cost - previous_cost
        previous_cost = cost
        evaluated = int(match["evaluated"])
        written = evaluations[evaluated]
        assert (int(match["solved"]), int(match["tasks"])) == (written["solved"], written["tasks"])
        # the latest evaluation: the one of this episode, or while that one still runs
        # beside the next episode, the one before it
        latest_before = max(e for e in evaluations if e < episode)
        assert evaluated in (latest_before, episode)
    last = metrics[-1]
    assert int(final["evaluated"]) == last["episode"] == 10
    assert (int(final["solved"]), int(final["tasks"])) == (last["solved"], last["tasks"])
    assert (int(final["transitions"]), int(final["cost"])) == (30, last["query_cost"])
    assert result.stdout.strip().endswith(f"solved {last['solved']}/{last['tasks']}")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_terminal_gets_a_bar_that_gives_way_to_a_line_too_wide(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("COLUMNS", "60")
    terminal = _Terminal()
    lines = ProgressLines(10, stream=terminal)
    lines.show("episode 1", 3)
    assert terminal.getvalue() == "\r\x1b[2K[###-------] episode 1"
    lines.show("x" * 50, 10)  # fits the 59 columns, the bar does not: the line alone
    assert terminal.getvalue().endswith("\r\x1b[2K" + "x" * 50)
    lines.show("y" * 80, 10)  # too wide even alone: cut to the width, marked
    assert terminal.getvalue().endswith("\r\x1b[2K" + "y" * 58 + "\N{HORIZONTAL ELLIPSIS}")
    lines.end("final")
    assert terminal.getvalue().endswith("\N{HORIZONTAL ELLIPSIS}\nfinal\n")


def test_a_log_gets_each_line_alone_and_quiet_gets_nothing() -> None:
    log = io.StringIO()
    lines = ProgressLines(10, stream=log)
    lines.show("episode 1", 3)
    lines.show("episode 2", 6)
    lines.end("final")
    assert log.getvalue() == "episode 1\nepisode 2\nfinal\n"
    silent = io.StringIO()
    quiet = ProgressLines(10, quiet=True, stream=silent)
    quiet.show("episode 1", 3)
    quiet.end("final")
    assert silent.getvalue() == ""


@pytest.mark.parametrize(
    ("seconds", "shown"), [(0.4, "0:00"), (59.6, "1:00"), (754, "12:34"), (3600 * 2 + 5, "2:00:05")]
)
def test_times_read_as_a_clock(seconds: float, shown: str) -> None:
    assert clock_time(seconds) == shown
