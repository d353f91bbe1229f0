"""Work shared with forked children (apl.background.share, apl.background.BackgroundMap)."""

from __future__ import annotations

import os
import time

import pytest

from apl import background
from apl.background import BackgroundError, BackgroundMap, share


def test_shared_jobs_give_their_results_in_order_whatever_the_processes() -> None:
    jobs = [lambda i=i: [i, i * 0.1, os.getpid()] for i in range(5)]
    here = share(jobs, 1)
    shared = share(jobs, 2)
    assert [r[:2] for r in shared] == [r[:2] for r in here] == [[i, i * 0.1] for i in range(5)]
    if hasattr(os, "fork"):  # the odd jobs ran in the child
        assert {r[2] for r in shared[1::2]} != {os.getpid()}
        assert {r[2] for r in shared[0::2]} == {os.getpid()}


def test_a_job_that_fails_in_the_child_is_computed_here(caplog: pytest.LogCaptureFixture) -> None:
    """A child that dies (here: a job that fails in any process but this one) costs time,
    not the result: its share is computed again in this process, with a warning."""
    parent = os.getpid()

    def only_here() -> str:
        if os.getpid() != parent:
            raise MemoryError("the child ran out of memory")
        return "done"

    assert share([lambda: "first", only_here], 2) == ["first", "done"]
    if hasattr(os, "fork"):
        assert "computing its share here" in caplog.text


def test_an_error_in_this_process_is_raised() -> None:
    def broken() -> None:
        raise ValueError("bad job")

    with pytest.raises(ValueError, match="bad job"):
        share([broken, lambda: 1], 2)


def test_only_a_childs_result_is_encoded() -> None:
    """A result computed here is returned as it is (no JSON round trip, so no cost); a
    child's crosses the pipe encoded and is decoded on arrival."""
    kept = (1, [2.5])
    shared = share([lambda: kept, lambda: (3, [4.5])], 2, encode=list, decode=tuple)
    assert shared[0] is kept
    assert shared[1] == (3, [4.5])


needs_fork = pytest.mark.skipif(not hasattr(os, "fork"), reason="no os.fork here")


@needs_fork
def test_mapped_jobs_come_back_in_order_from_children_that_take_the_next_job() -> None:
    """A slow job does not hold up the ones after it: the other child takes them."""

    def job(i: int) -> list[int]:
        if i == 0:
            time.sleep(0.5)
        return [i, os.getpid()]

    work = BackgroundMap([lambda i=i: job(i) for i in range(6)], 2)
    results = work.result()
    assert [r[0] for r in results] == list(range(6))
    slow, *rest = (r[1] for r in results)
    assert os.getpid() not in {slow, *rest}
    assert set(rest) == {next(p for p in rest if p != slow)}, "one child took all the rest"
    assert work.wall_s >= 0.5


def test_mapped_jobs_run_here_without_fork_and_give_the_same_results() -> None:
    jobs = [lambda i=i: (i, i * 0.5) for i in range(4)]
    here = BackgroundMap(jobs, 2, fork=False).result()
    assert here == [(i, i * 0.5) for i in range(4)]
    if hasattr(os, "fork"):
        forked = BackgroundMap(jobs, 3, encode=list, decode=tuple).result()
        assert forked == here


@needs_fork
def test_a_mapped_job_that_fails_fails_the_whole_map() -> None:
    def broken() -> None:
        raise ValueError("bad job")

    with pytest.raises(BackgroundError, match="bad job"):
        BackgroundMap([lambda: 1, broken, lambda: 2], 2).result()


def test_a_map_needs_a_worker() -> None:
    with pytest.raises(ValueError, match="n_jobs must be at least 1"):
        BackgroundMap([lambda: 1], 0)


@needs_fork
def test_a_mapped_job_past_its_limit_is_reported_and_its_children_stopped() -> None:
    """A child stuck on a job (here: one that sleeps) is not waited for past the job's
    limit: the map fails naming the job, and no child is left running."""
    stuck_for = 600.0

    def job(i: int) -> int:
        if i == 1:
            time.sleep(stuck_for)
        return i

    work = BackgroundMap([lambda i=i: job(i) for i in range(4)], 2, job_limit_s=1.0)
    pids = [child._pid for child in work._children]
    start = time.monotonic()
    with pytest.raises(BackgroundError, match=r"job 1 ran \d+ s in a forked child"):
        work.result()
    assert time.monotonic() - start < stuck_for / 10
    for pid in pids:  # reaped: waiting on them again finds no such child
        with pytest.raises(ChildProcessError):
            os.waitpid(pid, os.WNOHANG)


@needs_fork
def test_a_shared_job_stuck_in_the_child_is_stopped_and_computed_here(
    monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    """A child of share() that takes far longer than this process took for its own part
    is stopped, and its part computed here, so a fit never waits forever."""
    monkeypatch.setattr(background, "SHARE_GRACE_S", 1.0)
    parent = os.getpid()

    def hangs_in_a_child() -> str:
        if os.getpid() != parent:
            time.sleep(600)
        return "done here"

    start = time.monotonic()
    assert share([lambda: "first", hangs_in_a_child], 2) == ["first", "done here"]
    assert time.monotonic() - start < 60
    assert "sent no result in" in caplog.text
