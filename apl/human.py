"""A person as the expert, asked at the terminal.

For each state the robot asks about, the person sees where the run stands (the episode,
the transitions taken of the budget), the objects' features and, when the domain can
render, the path of a picture of the state saved in the run directory. Then each atom is
asked in turn, with a counter (query k of n in this state, answers given so far), the
predicate's meaning in words (the domain's ``predicate_meanings``, its arguments named),
the features of the atom's arguments and a picture of the question (the atom in its
caption, its arguments marked), and answered with y, n or s (skip).

Every answer is appended to ``human_answers.jsonl`` in the run directory and flushed to
disk at once, keyed by the state's exact features and the atom, so a run that is
interrupted (Ctrl-C, a closed terminal) and resumed asks nothing twice: the answers already
given are read back instead of asked, and the first question of the resumed run says how
many there are.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

import numpy as np

from apl.runfiles import RunFileError, check_regular, jsonl, parse_json
from apl.structs import GroundAtom, Object, State

ANSWERS_FILE = "human_answers.jsonl"


def state_key(state: State) -> str:
    """A stable key for a state: the hash of its exact features."""
    return hashlib.sha1(json.dumps(state.to_json(), sort_keys=True).encode()).hexdigest()[:16]


#: a placeholder of a predicate's meaning: ``{0}`` is the atom's first argument
_ARGUMENT = re.compile(r"\{(\d+)\}")


def meaning_of(atom: GroundAtom, meanings: Mapping[str, str]) -> str | None:
    """The meaning ``meanings`` gives ``atom``'s predicate, each ``{i}`` in it replaced by
    the name of the atom's argument i; None when it gives none."""
    text = meanings.get(atom.predicate.name)
    if text is None:
        return None
    names = [o.name for o in atom.objects]
    return _ARGUMENT.sub(lambda m: names[int(m[1])] if int(m[1]) < len(names) else m[0], text)


@dataclass(frozen=True)
class Position:
    """Where a learning run stands when the expert is asked."""

    #: the episode under way, counting from 1, and the most the run takes
    episode: int
    episodes: int
    #: transitions taken so far, and the budget
    transitions: int
    budget: int

    def __str__(self) -> str:
        return (
            f"episode {self.episode} of {self.episodes}, "
            f"transitions {self.transitions} of {self.budget}"
        )


class HumanExpert:
    """Asks a person; remembers every answer on disk.

    ``meanings`` maps a predicate's name to its meaning in words (a domain's
    ``predicate_meanings``); ``picture``, when given, draws each question's picture: the
    state with a caption and the named objects marked (:func:`apl.pictures.picture`);
    ``position``, when set (the learning loop sets it), says where the run stands, for the
    counter shown with each state."""

    def __init__(
        self,
        run_dir: Path,
        render: Callable[[State], np.ndarray] | None = None,
        stdin: TextIO | None = None,
        stdout: TextIO | None = None,
        meanings: Mapping[str, str] | None = None,
        picture: Callable[[State, str, Sequence[Object]], np.ndarray] | None = None,
    ) -> None:
        self.run_dir = run_dir
        self.render = render
        self.picture = picture
        self.stdin = stdin or sys.stdin
        self.stdout = stdout or sys.stdout
        self.meanings: Mapping[str, str] = meanings or {}
        self.position: Callable[[], Position] | None = None
        self.path = run_dir / ANSWERS_FILE
        self.known: dict[tuple[str, str], bool | None] = {}
        if check_regular(self.path):
            self._read_answers()
        #: the answers read back from disk, announced at the first query
        self.saved = len(self.known)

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
        if self.saved:
            self.stdout.write(
                f"\n{self.saved} saved answer(s) in {self.path} are reused: "
                "a question answered there is not asked again.\n"
            )
            self.stdout.flush()
            self.saved = 0
        key = state_key(state)
        todo = [a for a in query if (key, repr(a)) not in self.known]
        if todo:
            self._show(state, key, len(query) - len(todo))
        for number, atom in enumerate(todo, start=1):
            self._explain(state, atom, f"query {number} of {len(todo)} in this state")
            if self.picture is not None:
                image = self.picture(state, f"Is {atom} true?", atom.objects)
                self._save(image, f"{key}-{number}", "picture of the question")
            self._record(key, atom, self._ask(atom))
        answers = []
        for atom in query:
            label = self.known[(key, repr(atom))]
            if label is not None:
                answers.append((atom, label))
        return answers

    def _show(self, state: State, key: str, reused: int) -> None:
        """The state: where the run stands, the objects' features and the picture's path;
        ``reused`` atoms of its query have saved answers."""
        out = self.stdout
        where = "" if self.position is None else f" ({self.position()})"
        out.write(f"\nThe robot asks about this state{where}:\n")
        for obj in state:
            out.write(f"  {_features(state, obj)}\n")
        if self.render is not None:
            try:
                image = self.render(state)
            except NotImplementedError:
                image = None
            if image is not None:
                self._save(image, key, "picture")
        if reused:
            out.write(f"  ({reused} atom(s) of this state have saved answers, not asked again)\n")
        out.flush()

    def _save(self, image: np.ndarray, name: str, what: str) -> None:
        """Write ``image`` as ``queries/NAME.png`` in the run directory and say where."""
        import matplotlib.pyplot as plt

        path = self.run_dir / "queries" / f"{name}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        plt.imsave(path, image)
        self.stdout.write(f"  {what}: {path}\n")
        self.stdout.flush()

    def _explain(self, state: State, atom: GroundAtom, counter: str) -> None:
        """What the person needs to answer ``atom``: the ``counter``, the answers given so
        far, the predicate's meaning with the arguments named, and their features."""
        meaning = meaning_of(atom, self.meanings)
        if meaning is None:
            meaning = f"(the domain gives {atom.predicate.name} no meaning in words)"
        out = self.stdout
        out.write(f"\n[{counter}; {len(self.known)} answer(s) given so far]\n")
        out.write(f"  {atom}: {meaning}\n")
        for obj in dict.fromkeys(atom.objects):
            out.write(f"    {_features(state, obj)}\n")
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


def _features(state: State, obj: Object) -> str:
    """``obj``'s name, type and features in ``state``, as one line."""
    values = zip(obj.type.feature_names, state[obj], strict=True)
    return f"{obj.name} ({obj.type.name}): {', '.join(f'{n}={v:.4g}' for n, v in values)}"
