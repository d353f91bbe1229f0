"""The human expert, driven through a real pseudo-terminal: answers typed in, one Ctrl-C,
and a resume that asks nothing twice and says how many saved answers it reuses."""

from __future__ import annotations

import json
import os
import pty
import re
import select
import signal
import sys
import time
from pathlib import Path

from apl.checkpoint import load
from apl.domains.pickplace1d import PickPlace1D
from apl.human import state_key

PROMPT = re.compile(rb"Is (\S+\(.*?\)) true\? \[y/n/s\] ")


def _drive(args: list[str], answers_before_interrupt: int | None) -> tuple[int, list[bytes], bytes]:
    """Run ``apl`` on a pty that is its controlling terminal; answer each prompt (s for
    Covers(b1, t1), y for Holding, n otherwise); after ``answers_before_interrupt`` answers
    type Ctrl-C. Returns (exit code, atoms asked, everything the terminal showed)."""
    pid, master = pty.fork()
    if pid == 0:  # the child: its terminal is the pty, so Ctrl-C becomes SIGINT
        # as a user's interactive shell gives it; a suite started in the background by a
        # shell without job control (`pytest &`) passes SIGINT on ignored
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.execv(sys.executable, [sys.executable, "-m", "apl.cli.main", *args])
    asked: list[bytes] = []
    buffer = shown = b""
    deadline = time.monotonic() + 600  # a hang guard: a busy 2-core machine took over 240 s
    status = None
    try:
        while time.monotonic() < deadline:
            done, code = os.waitpid(pid, os.WNOHANG)
            if done:
                status = code
                break
            ready, _, _ = select.select([master], [], [], 0.5)
            if not ready:
                continue
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                continue
            buffer += chunk
            shown += chunk
            while (match := PROMPT.search(buffer)) is not None:
                buffer = buffer[match.end() :]
                atom = match.group(1)
                asked.append(atom)
                if answers_before_interrupt is not None and len(asked) > answers_before_interrupt:
                    os.write(master, b"\x03")  # the terminal's interrupt key
                    break
                reply = b"s" if atom == b"Covers(b1, t1)" else b"y" if b"Holding" in atom else b"n"
                os.write(master, reply + b"\n")
        if status is None:
            os.kill(pid, signal.SIGKILL)
            _, status = os.waitpid(pid, 0)
        return os.waitstatus_to_exitcode(status), asked, shown
    finally:
        os.close(master)


def test_human_answers_survive_an_interruption(tmp_path: Path) -> None:
    config = tmp_path / "fast.toml"
    config.write_text("demos = 5\nsampler_iterations = 50\n[classifier_options]\nmax_iter = 100\n")
    run = tmp_path / "run"
    args = ["learn", "--expert", "human", "--approach", "ask-all", "--transitions", "2",
            "--tasks", "2", "--config", str(config), "--out", str(run)]  # fmt: skip
    code, first, shown = _drive(args, answers_before_interrupt=5)
    assert code == 130, "Ctrl-C stops the run with exit code 130"
    # each query: where the run stands, its counter, the meaning with the arguments named
    assert b"The robot asks about this state (episode 1 of 1, transitions 0 of 2):" in shown
    assert b"[query 1 of 7 in this state; 0 answer(s) given so far]" in shown
    assert b"  Covers(b0, t0): block b0 is down (held=0) and spans target t0" in shown
    saved = [json.loads(line) for line in (run / "human_answers.jsonl").read_text().splitlines()]
    assert len(saved) == 5 and [row["atom"] for row in saved] == [a.decode() for a in first[:5]]

    code, second, shown = _drive(["learn", "--resume", str(run)], answers_before_interrupt=None)
    assert code == 0
    assert f"5 saved answer(s) in {run / 'human_answers.jsonl'} are reused".encode() in shown
    # the same atoms recur in later states; what matters is no (state, atom) is asked twice
    rows = [json.loads(line) for line in (run / "human_answers.jsonl").read_text().splitlines()]
    keys = [(row["state"], row["atom"]) for row in rows]
    assert len(keys) == len(set(keys)), "an answer was asked for twice"
    assert len(rows) == 5 + len(second)
    # every answer given, before the interruption and after, is in the finished run's
    # dataset with the person's label, and every skip (Covers(b1, t1)) is left out of it
    answers = {key: row["label"] for key, row in zip(keys, rows, strict=True)}
    skipped = {key for key, label in answers.items() if label is None}
    assert skipped and all(atom == "Covers(b1, t1)" for _, atom in skipped)
    dataset = load(run / "checkpoint.json", PickPlace1D()).dataset
    labels = {(state_key(ex.state), repr(ex.atom)): ex.label for ex in dataset}
    assert not skipped & set(labels), "a skipped answer reached the dataset"
    assert all(labels[key] == label for key, label in answers.items() if label is not None)
    assert json.loads((run / "config.json").read_text())["expert"] == "human"
