"""A person as the expert, asked at the terminal.

For each query the person sees the state (the objects' features, and a rendered PNG saved
in the run directory when the domain can render) and answers each atom with y, n or s
(skip). Every answer is appended to ``human_answers.jsonl`` in the run directory and
flushed to disk at once, keyed by the state's exact features and the atom, so a run that
is interrupted (Ctrl-C, a closed terminal) and resumed asks nothing twice: the answers
already given are read back instead of asked.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from apl.runfiles import RunFileError, check_regular, jsonl, parse_json
from apl.structs import GroundAtom, State

ANSWERS_FILE = "human_answers.jsonl"


def state_key(state: State) -> str:
    """A stable key for a state: the hash of its exact features."""
    return hashlib.sha1(json.dumps(state.to_json(), sort_keys=True).encode()).hexdigest()[:16]


class HumanExpert:
    """Asks a person; remembers every answer on disk."""

    def __init__(
        self,
        run_dir: Path,
        render: Callable[[State], np.ndarray] | None = None,
        stdin: TextIO | None = None,
        stdout: TextIO | None = None,
    ) -> None:
        self.run_dir = run_dir
        self.render = render
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout
        self.path = run_dir / ANSWERS_FILE
        self.known: dict[tuple[str, str], bool | None] = {}
        if check_regular(self.path):
            self._read_answers()

    def _read_answers(self) -> None:
        """The answers on disk; a line that is not JSON (cut short by a kill) is asked
        again, one that is JSON but not an answer is refused naming the file and line."""
        for number, line in jsonl(self.path):
            where = f"{self.path}:{number}"
            try:
                row = parse_json(line, where)
            except RunFileError as err:
                if ": not valid JSON: " in str(err):
                    continue
                raise
            if (
                not isinstance(row, dict)
                or not isinstance(row.get("state"), str)
                or not isinstance(row.get("atom"), str)
                or not isinstance(row.get("label", 0), bool | None)
            ):
                raise RunFileError(
                    f"{where}: not an answer: an object with text 'state' and 'atom' and a "
                    "'label' of true, false or null"
                )
            self.known[(row["state"], row["atom"])] = row["label"]

    def answer(self, state: State, query: Sequence[GroundAtom]) -> list[tuple[GroundAtom, bool]]:
        key = state_key(state)
        todo = [a for a in query if (key, repr(a)) not in self.known]
        if todo:
            self._show(state, key)
        for atom in todo:
            self._record(key, atom, self._ask(atom))
        answers = []
        for atom in query:
            label = self.known[(key, repr(atom))]
            if label is not None:
                answers.append((atom, label))
        return answers

    def _show(self, state: State, key: str) -> None:
        out = self.stdout
        out.write("\nThe robot asks about this state:\n")
        for obj in state:
            feats = ", ".join(
                f"{n}={v:.4g}" for n, v in zip(obj.type.feature_names, state[obj], strict=True)
            )
            out.write(f"  {obj.name} ({obj.type.name}): {feats}\n")
        if self.render is not None:
            try:
                image = self.render(state)
            except NotImplementedError:
                image = None
            if image is not None:
                import matplotlib.pyplot as plt

                path = self.run_dir / "queries" / f"{key}.png"
                path.parent.mkdir(parents=True, exist_ok=True)
                plt.imsave(path, image)
                out.write(f"  picture: {path}\n")
        out.flush()

    def _ask(self, atom: GroundAtom) -> bool | None:
        while True:
            self.stdout.write(f"Is {atom} true? [y/n/s] ")
            self.stdout.flush()
            line = self.stdin.readline()
            if not line:
                raise KeyboardInterrupt("the expert's input ended")
            reply = line.strip().lower()
            if reply in ("y", "yes"):
                return True
            if reply in ("n", "no"):
                return False
            if reply in ("s", "skip"):
                return None
            self.stdout.write("  answer y (yes), n (no) or s (skip)\n")

    def _record(self, key: str, atom: GroundAtom, label: bool | None) -> None:
        self.known[(key, repr(atom))] = label
        self.run_dir.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as handle:
            handle.write(json.dumps({"state": key, "atom": repr(atom), "label": label}) + "\n")
            handle.flush()
            os.fsync(handle.fileno())
