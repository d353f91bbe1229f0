"""Work shared with forked children (apl.background.share)."""

from __future__ import annotations

import os

import pytest

from apl.background import share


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
