"""The files of a run folder, named in one place.

A run folder is written by the loop and read by the sweep, the results folder, the report,
``apl plan --run`` and the Python API. Each of them once spelled the file names itself
(``"metrics.jsonl"`` in six modules) and parsed metrics.jsonl its own way; :class:`RunDir`
is the one place that knows the layout, so a file renamed or added is changed here::

    RUN/
        config.json          the run's settings (LearnConfig.to_json())
        checkpoint.json      everything a resume needs, written after each episode
        metrics.jsonl        one line per evaluation
        log.txt              apl's log for the run
        plugins.json         the drop-in plugin folders the run used, if any
        build.json           the apl commit that started the run, and each resume's (apl.provenance)
        learned/domain.pddl  the current learned operators
        learned/problems/    each test task as a PDDL problem over them
        snapshots/           Covers snapshots (PickPlace1D): PREDICATE_epNNNN.npz
        human_answers.jsonl  a person's answers, with ``--expert human`` (apl.human)
        queries/             the pictures shown to that person
        .apl.lock            the owner's lock (apl.runlock)
        .apl-folder          the marker of a folder apl made (apl.owned), written first

It only names and reads; writing stays with the loop, which owns the order of writes that
makes a killed run resumable (apl.loop).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from apl.owned import MARKER


@dataclass(frozen=True)
class RunDir:
    """The paths of the run folder ``path``, and the reads several modules need."""

    path: Path

    @property
    def config(self) -> Path:
        return self.path / "config.json"

    @property
    def checkpoint(self) -> Path:
        return self.path / "checkpoint.json"

    @property
    def metrics(self) -> Path:
        return self.path / "metrics.jsonl"

    @property
    def log(self) -> Path:
        return self.path / "log.txt"

    @property
    def plugins(self) -> Path:
        return self.path / "plugins.json"

    @property
    def build(self) -> Path:
        return self.path / "build.json"

    @property
    def lock(self) -> Path:
        return self.path / ".apl.lock"

    @property
    def marker(self) -> Path:
        return self.path / MARKER

    @property
    def answers(self) -> Path:
        """A person's answers, with ``--expert human``."""
        from apl.human import ANSWERS_FILE  # numpy: imported by every caller already

        return self.path / ANSWERS_FILE

    @property
    def queries(self) -> Path:
        """The pictures of the states a person is asked about."""
        return self.path / "queries"

    def written(self) -> tuple[Path, ...]:
        """Every file and folder a run writes in the run folder (a folder with all it
        holds): what must not be a symbolic link (apl.runlock)."""
        return (self.marker, self.lock, self.log, self.config, self.build, self.plugins,
                self.checkpoint, self.metrics, self.answers, self.learned_domain.parent,
                self.snapshots, self.queries)  # fmt: skip

    def temporary_folders(self) -> tuple[Path, ...]:
        """The folders a run writes files into atomically, where a killed write leaves its
        temporary (apl.io.remove_temporaries): the run folder, learned/, learned/problems/
        and snapshots/, each without its subfolders."""
        learned = self.learned_domain.parent
        return (self.path, learned, learned / "problems", self.snapshots)

    @property
    def learned_domain(self) -> Path:
        return self.path / "learned" / "domain.pddl"

    def problem(self, name: str) -> Path:
        """The learned PDDL problem of the test task ``name``."""
        return self.path / "learned" / "problems" / f"{name}.pddl"

    @property
    def snapshots(self) -> Path:
        return self.path / "snapshots"

    def snapshot(self, predicate: str, episode: int) -> Path:
        return self.snapshots / f"{predicate}_ep{episode:04d}.npz"

    def snapshot_files(self) -> list[Path]:
        """The run's snapshots, in name order (by predicate, then episode)."""
        return sorted(self.snapshots.glob("*_ep*.npz"))

    def read_metrics(self) -> list[dict[str, Any]]:
        """metrics.jsonl as one dict per evaluation, each line checked
        (:func:`apl.runfiles.read_metrics`); empty when there is none yet."""
        from apl.runfiles import read_metrics  # it names files through this class

        return read_metrics(self.metrics)

    def done(self) -> bool | None:
        """The checkpoint's done flag, its checksums checked; None when the folder has no
        checkpoint."""
        if not self.checkpoint.exists():
            return None
        from apl.checkpoint import read_progress

        return read_progress(self.checkpoint)[0].done
