"""A wall-clock limit on a plugin call that might never return.

A plugin's ``fit`` is arbitrary code: one stuck in a loop would hang an overnight run with
nothing to show. :func:`time_limit` interrupts the block with :class:`TimeLimitExceeded`
once it has run for its limit, so the run stops with an error instead of hanging (the last
checkpoint stays as it was, and the run resumes from it).

In the main thread (``apl learn``) it uses ``SIGALRM``. In another thread (a Dask
worker's, in a sweep), where signals cannot be used, a timer thread raises the exception
in the block's thread through ``PyThreadState_SetAsyncExc``, CPython's documented way to
do so. Either way the interruption lands between Python bytecodes: a plugin stuck inside
one long C call (rare; numpy and torch return to Python often) is stopped only when that
call returns.
"""

from __future__ import annotations

import ctypes
import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType


class TimeLimitExceeded(Exception):
    """A block ran past its limit and was interrupted."""


@contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Raise :class:`TimeLimitExceeded` inside the block once it has run ``seconds``.

    ``None`` means no limit. The previous SIGALRM handler is put back after; the timer is
    apl's alone (nothing else in apl sets one), so limits do not nest.
    """
    if seconds is None:
        yield
        return
    if threading.current_thread() is not threading.main_thread():
        with _async_limit(seconds):
            yield
        return

    def expire(signum: int, frame: FrameType | None) -> None:
        raise TimeLimitExceeded(f"did not finish within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@contextmanager
def _async_limit(seconds: float) -> Iterator[None]:
    """The limit for a thread other than the main one: a timer raises in this thread.

    The lock orders the timer against the block's end: once the block is over the timer
    raises nothing, and an exception the timer set but the thread has not yet received
    is withdrawn, so it cannot surface after the block.
    """
    target = ctypes.c_ulong(threading.get_ident())
    lock = threading.Lock()
    state = {"over": False, "fired": False}

    def expire() -> None:
        with lock:
            if not state["over"]:
                ctypes.pythonapi.PyThreadState_SetAsyncExc(
                    target, ctypes.py_object(TimeLimitExceeded)
                )
                state["fired"] = True

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield
    except TimeLimitExceeded as err:
        if err.args:  # raised by the block itself, not by the timer
            raise
        raise TimeLimitExceeded(f"did not finish within {seconds:g} s") from None
    finally:
        with lock:
            state["over"] = True
            if state["fired"]:  # withdraw it if it has not been received yet
                ctypes.pythonapi.PyThreadState_SetAsyncExc(target, None)
        timer.cancel()
