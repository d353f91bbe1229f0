"""Work run in a forked child process, whose JSON-able result the parent collects later.

The learning loop evaluates its models on the test tasks after an episode, and nothing it
does next depends on the result: the evaluation's planning and simulation read the models
and write only a metrics line. So the evaluation can run beside the next episode's
exploration and retraining, on the other core. A forked child starts with the parent's
memory as it is at the fork (models, simulator, planner), so nothing has to be pickled
or rebuilt, and the parent may change its own copies at once. The child sends back one
JSON document through a pipe and ends with ``os._exit``, running none of the parent's
exit handlers.

Where ``os.fork`` does not exist, or the caller asks for it, the work runs in this
process at once; the result is the same either way.

:func:`share` uses the same children the other way round: to split one piece of work
whose parts are independent (the batches of members of one ensemble fit) over both
cores, waiting for all of it. :class:`BackgroundMap` is the two together: independent jobs
(an evaluation's test tasks) over several children at once, collected later.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import multiprocessing
import os
import select
import signal
import time
from collections.abc import Callable, Sequence
from typing import Any, Generic, TypeVar

from threadpoolctl import ThreadpoolController

from apl.lifeline import die_with_parent

log = logging.getLogger(__name__)

T = TypeVar("T")

#: how many times as long as this process took for its share of :func:`share` a child may
#: take for its own, plus :data:`SHARE_GRACE_S`, before it is taken for stuck
SHARE_FACTOR = 20.0
SHARE_GRACE_S = 60.0
#: how often :meth:`BackgroundMap.result` looks at how long each child's job has run
_POLL_S = 0.5


def _same(value: Any) -> Any:
    """No encoding: the result is JSON-able as it is."""
    return value


def one_openmp_thread() -> None:
    """In a child just forked: run every OpenMP library loaded here on one thread.

    An OpenMP thread pool that a parallel region started in the parent does not survive
    ``fork``: the child inherits the pool's bookkeeping but not its threads, so its next
    parallel region on more than one thread waits for them forever (scikit-learn's k-NN,
    whose pairwise reductions run on the libgomp that torch loads). A region on one thread
    needs no pool. The libraries are looked up afresh, since a plugin may have loaded one
    after any earlier lookup.
    """
    ThreadpoolController().limit(limits=1, user_api="openmp")


class BackgroundError(RuntimeError):
    """The child failed; the message carries its exception."""


class Background:
    """``compute()``, run in a forked child (or here, with ``fork=False``)."""

    def __init__(self, compute: Callable[[], Any], fork: bool = True) -> None:
        self._result: Any = None
        self._pid = 0
        self._fd = -1
        if not (fork and hasattr(os, "fork")):
            self._result = compute()
            return
        read, write = os.pipe()
        parent = os.getpid()
        pid = os.fork()
        if pid == 0:  # the child: compute, send, leave without running the parent's cleanup
            die_with_parent(parent)
            one_openmp_thread()
            os.close(read)
            logging.disable(logging.CRITICAL)  # the parent logs what the result says
            try:
                message = json.dumps({"result": compute()})
            except BaseException as err:
                message = json.dumps({"error": f"{type(err).__name__}: {err}"})
            with os.fdopen(write, "w", encoding="utf-8") as out:
                out.write(message)
            os._exit(0)
        os.close(write)
        self._pid, self._fd = pid, read

    def cancel(self) -> None:
        """Stop the child if it still runs, and reap it (no zombie is left behind)."""
        if self._pid == 0:
            return
        with contextlib.suppress(ProcessLookupError):
            os.kill(self._pid, signal.SIGKILL)
        os.waitpid(self._pid, 0)
        os.close(self._fd)
        self._pid = 0

    def __del__(self) -> None:  # a job dropped without result() or cancel(): reap it
        if self._pid:
            self.cancel()

    def ready(self, wait_s: float) -> bool:
        """Whether the result can be collected now, waiting up to ``wait_s`` seconds for
        the child to send it (or to end)."""
        if self._pid == 0:
            return True
        readable, _, _ = select.select([self._fd], [], [], max(0.0, wait_s))
        return bool(readable)

    def result(self, limit_s: float | None = None) -> Any:
        """Wait for the child and return what ``compute()`` returned; raises
        :class:`BackgroundError` if it raised or died, or if ``limit_s`` seconds passed
        without a result (the child is then stopped)."""
        if self._pid == 0:
            return self._result
        if limit_s is not None and not self.ready(limit_s):
            self.cancel()
            raise BackgroundError(f"the background process sent no result in {limit_s:g} s")
        with os.fdopen(self._fd, encoding="utf-8") as pipe:
            text = pipe.read()
        _, status = os.waitpid(self._pid, 0)
        self._pid = 0
        if not text:
            raise BackgroundError(f"the background process ended (status {status}) with no result")
        message = json.loads(text)
        if "error" in message:
            raise BackgroundError(message["error"])
        self._result = message["result"]
        return self._result


def share(
    jobs: Sequence[Callable[[], T]],
    n_jobs: int,
    encode: Callable[[T], Any] = _same,
    decode: Callable[[Any], T] = _same,
) -> list[T]:
    """Each job's result, in order, the jobs dealt out in turn to ``n_jobs`` processes:
    this one and up to ``n_jobs - 1`` forked children, run at the same time.

    A child sends ``encode(result)``, which must be JSON-able, and the parent keeps
    ``decode`` of it; the jobs run here keep their results as they are, since only a
    child's result has to cross a pipe. A child that fails (killed, out of memory, an
    exception, or still busy :data:`SHARE_FACTOR` times as long as this process took for
    its own share plus :data:`SHARE_GRACE_S`, when it is stopped) has its jobs computed
    here afterwards, with a warning. So the results never
    depend on ``n_jobs`` or on whether a fork worked, provided ``decode(encode(r))``
    equals ``r`` (lists, not tuples; floats and ints round-trip exactly).
    """
    workers = max(1, min(n_jobs, len(jobs)))
    shares = [range(w, len(jobs), workers) for w in range(workers)]
    children = [Background(_run_share(jobs, part, encode)) for part in shares[1:]]
    results: list[Any] = [None] * len(jobs)
    start = time.perf_counter()
    for i in shares[0]:
        results[i] = jobs[i]()
    # a child has as much work as this process had: one that takes many times longer is
    # stuck (a thread pool that did not survive the fork, a lock held at the fork)
    deadline = time.perf_counter() + SHARE_FACTOR * (time.perf_counter() - start) + SHARE_GRACE_S
    for part, child in zip(shares[1:], children, strict=True):
        try:
            limit = max(0.0, deadline - time.perf_counter())
            values = [decode(value) for value in child.result(limit)]
        except BackgroundError as err:
            log.warning("a forked worker failed (%s); computing its share here", err)
            values = [jobs[i]() for i in part]
        for i, value in zip(part, values, strict=True):
            results[i] = value
    return results


def _run_share(
    jobs: Sequence[Callable[[], T]], part: range, encode: Callable[[T], Any]
) -> Callable[[], list[Any]]:
    """What one worker of :func:`share` computes: its jobs' encoded results, in order."""
    return lambda: [encode(jobs[i]()) for i in part]


class BackgroundMap(Generic[T]):
    """Each job's result, in order, computed by up to ``n_jobs`` forked children at once.

    A child takes the next job no child has taken whenever it finishes one, so jobs of
    very different lengths (an evaluation's solved tasks take a second, its hopeless ones
    ten) even out over the children. Nothing is computed in this process, which goes on
    with its own work meanwhile; :meth:`result` waits for the children. A child sends
    ``encode(result)`` (JSON-able) and this process keeps ``decode`` of it. With
    ``fork=False``, or where ``os.fork`` does not exist, the jobs run here at once, in
    order, and are kept as they are; the results are then the same, provided each job's
    result does not depend on which jobs ran before it in the same process.
    """

    def __init__(
        self,
        jobs: Sequence[Callable[[], T]],
        n_jobs: int,
        *,
        fork: bool = True,
        encode: Callable[[T], Any] = _same,
        decode: Callable[[Any], T] = _same,
        job_limit_s: float | None = None,
    ) -> None:
        if n_jobs < 1:
            raise ValueError(f"n_jobs must be at least 1, got {n_jobs}")
        self._decode = decode
        self._count = len(jobs)
        self._job_limit_s = job_limit_s
        start = time.perf_counter()
        if not (fork and hasattr(os, "fork")):
            self._here: list[T] | None = [job() for job in jobs]
            self.wall_s = time.perf_counter() - start
            self._children: list[Background] = []
            return
        self._here = None
        self.wall_s = 0.0
        workers = max(1, min(n_jobs, len(jobs)))
        context = multiprocessing.get_context("fork")
        # memory the children share: the index of the next job to take, and for each child
        # the job it works on and when it began it (the monotonic clock is the machine's)
        taken = context.Value("i", 0)
        self._job = context.Array("i", [-1] * workers, lock=False)
        self._began = context.Array("d", [0.0] * workers, lock=False)

        def work(w: int) -> dict[str, Any]:
            done: list[list[Any]] = []
            while True:
                with taken.get_lock():
                    i = taken.value
                    taken.value += 1
                if i >= len(jobs):
                    self._job[w] = -1
                    return {"done": done, "wall_s": time.perf_counter() - start}
                self._began[w], self._job[w] = time.monotonic(), i
                done.append([i, encode(jobs[i]())])

        self._children = [Background(functools.partial(work, w)) for w in range(workers)]

    def cancel(self) -> None:
        """Stop the children that still run, and reap them."""
        for child in self._children:
            child.cancel()

    def result(self) -> list[T]:
        """Wait for every child; each job's result in the jobs' order. Raises
        :class:`BackgroundError` if a child raised or died (its jobs are then missing), or
        if one job ran past ``job_limit_s`` seconds (every child is then stopped)."""
        if self._here is not None:
            return self._here
        found: dict[int, Any] = {}
        try:
            for w, child in enumerate(self._children):
                while not child.ready(_POLL_S):
                    self._check_limit(w)
                message = child.result()
                found.update((i, value) for i, value in message["done"])
                self.wall_s = max(self.wall_s, message["wall_s"])
        finally:
            self.cancel()
        missing = self._count - len(found)
        if missing:
            raise BackgroundError(f"{missing} of {self._count} jobs came back from no child")
        self._here = [self._decode(found[i]) for i in range(self._count)]
        return self._here

    def _check_limit(self, w: int) -> None:
        """Raise :class:`BackgroundError` if child ``w``'s job has run past the limit."""
        if self._job_limit_s is None or self._job[w] < 0:
            return
        ran = time.monotonic() - self._began[w]
        if ran > self._job_limit_s:
            raise BackgroundError(
                f"job {self._job[w]} ran {ran:.0f} s in a forked child, past its limit of "
                f"{self._job_limit_s:g} s; the child was stopped"
            )
