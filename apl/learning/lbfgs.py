"""L-BFGS run on k independent problems at once, each with its own history and step size.

The ensemble trains k small networks on k training sets. Adam needs thousands of steps to
bring every training row's loss under the ensemble's tolerance; a quasi-Newton method
needs a few hundred. ``torch.optim.LBFGS`` over the members' summed loss would couple
them: one curvature history and one line search for all k, so the worst-conditioned
member sets every member's step. Here each problem keeps its own L-BFGS memory and its
own backtracking line search, and every evaluation still runs the k problems in one
batched forward and backward pass (the caller's ``objective``), so the cost of a step is
that of one batched network, and a problem that has met its stopping rule drops out of
the batch.

Two choices make an iteration cheap, because with a few thousand parameters per problem
the cost of a step is mostly the number of calls, not arithmetic:

* **The line searches do not wait for each other.** Each call of ``objective`` evaluates
  one trial point of every running problem: a problem whose trial was rejected tries a
  shorter step while one whose trial was accepted tries its next direction, in the same
  call. (Waiting for every backtracking problem before any takes its next step made 2.2
  calls per iteration with ten problems, since in most iterations at least one of ten
  backtracks; see docs/performance.md.)
* **The search direction comes from the compact form** of the L-BFGS matrix (Byrd,
  Nocedal and Schnabel, 1994): a handful of batched products with the (k, m, n) memory
  and two (k, m, m) solves, instead of the two-loop recursion's 4m calls.

A problem that cannot lower its loss any more stops at once, instead of taking steps too
short to change its parameters (see :func:`minimize`): at a minimum on a ReLU kink the
line search used to end by accepting such a step by rounding noise, every iteration,
until the iteration cap; on one hard ``Covers`` set that was three quarters of all
evaluations.

Arithmetic is per problem: no quantity mixes two of them, so a problem's path is the
same whatever else shares its batch, up to floating-point differences in the caller's
batched kernels. It is written in numpy, not torch: each call is a few operations on
arrays of a few thousand numbers, where a torch call's overhead (several microseconds)
was most of the cost; numpy's is about one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: the shortest step a line search tries, relative to 1 + |x|_inf (see minimize)
_MIN_STEP = 1e-12

#: objective(x, idx) -> (loss (a,), gradient (a, n), done (a,)) for the rows x (a, n) of
#: problems idx (a,): the loss and its gradient at x, and whether x meets the caller's
#: stopping rule (the ensemble's: every training row's loss below its tolerance)
Objective = Callable[[Array, NDArray[np.int_]], tuple[Array, Array, NDArray[np.bool_]]]


@dataclass(frozen=True)
class LbfgsResult:
    """Where each problem ended, and how."""

    x: Array  # (k, n) final parameters
    loss: Array  # (k,) loss at x
    done: NDArray[np.bool_]  # (k,) whether x met the stopping rule
    iterations: NDArray[np.int_]  # (k,) accepted steps taken


class _Memory:
    """Each problem's last m curvature pairs, in a ring buffer, with their inner products.

    ``pairs`` (a, 2m, n) holds each problem's s vectors (rows 0..m-1) and y vectors (rows
    m..2m-1), one slot per pair, so that one batched product reads both; ``SY[i, j]`` =
    s_i . y_j and ``YY[i, j]`` = y_i . y_j (a, m, m); ``held`` (a, m) which slots hold a
    pair; ``slot`` (a,) where each problem's next pair goes (its oldest when the ring is
    full). A slot without a pair is all zeros, so it adds nothing to a product.

    Reading the (a, 2m, n) buffer is most of a direction's cost, so it is read twice per
    direction and not at all to add a pair: a new pair (s, y) is staged, and added by the
    next direction (which its problem needs at once), whose first product [S Y]^T g gives
    S^T y and Y^T y as differences with the previous direction's (y being the change of
    gradient), while Y^T s = t Y^T d comes from the previous direction's small products.
    """

    def __init__(self, a: int, m: int, n: int) -> None:
        self.pairs = np.zeros((a, 2 * m, n))
        self.SY, self.YY = np.zeros((a, m, m)), np.zeros((a, m, m))
        self.held = np.zeros((a, m), dtype=bool)
        self.slot = np.zeros(a, dtype=np.int64)
        self.gamma = np.ones(a)  # s.y / y.y of the newest pair: the initial Hessian's scale
        self.Pg = np.zeros((a, 2 * m))  # [S Y]^T g of each problem's last direction
        self.Yd = np.zeros((a, m))  # Y^T d of that direction
        self.staged = np.zeros(a, dtype=bool)  # a pair waits in s, y, sy, t
        self.s, self.y = np.zeros((a, n)), np.zeros((a, n))
        self.sy, self.t = np.zeros(a), np.zeros(a)

    def keep(self, rows: NDArray[np.bool_]) -> None:
        """Keep only the problems ``rows`` (the others have ended)."""
        for name, value in vars(self).items():
            setattr(self, name, value[rows])

    def forget(self, rows: NDArray[np.int_]) -> None:
        """Empty the memory of problems ``rows``: their next step is steepest descent."""
        for array in (self.pairs, self.SY, self.YY, self.held, self.Pg, self.Yd, self.staged):
            array[rows] = 0

    def stage(self, rows: NDArray[np.int_], s: Array, y: Array, t: Array) -> None:
        """Problems ``rows`` took the step s = t d of their last direction d, and their
        gradient changed by y (rows of s, y, t outside ``rows`` are ignored); the pair
        goes into the memory with their next direction."""
        self.s[rows], self.y[rows], self.t[rows] = s[rows], y[rows], t[rows]
        self.sy[rows] = np.einsum("an,an->a", s[rows], y[rows])
        self.staged[rows] = True

    def _add_staged(self, P: Array, g: Array) -> None:
        """Put each staged pair into its problem's next slot, dropping the oldest pair (a
        pair with s.y <= 1e-10 is not kept: its slot is emptied), and patch P = [S Y]^T g
        (a, 2m), made before, to the memory after."""
        rows = np.flatnonzero(self.staged)
        if rows.size == 0:
            return
        m = self.held.shape[1]
        j = self.slot[rows]
        sy = self.sy[rows]
        keep = sy > 1e-10
        s = np.where(keep[:, None], self.s[rows], 0.0)
        y = np.where(keep[:, None], self.y[rows], 0.0)
        k = keep[:, None]
        S_y = np.where(k, P[rows, :m] - self.Pg[rows, :m], 0.0)  # s_i . y, y = g - g_before
        Y_y = np.where(k, P[rows, m:] - self.Pg[rows, m:], 0.0)
        s_Y = np.where(k, self.t[rows, None] * self.Yd[rows], 0.0)  # s . y_i = t d . y_i
        yy = np.einsum("an,an->a", y, y)
        self.SY[rows, j, :], self.SY[rows, :, j], self.SY[rows, j, j] = s_Y, S_y, sy * keep
        self.YY[rows, j, :], self.YY[rows, :, j], self.YY[rows, j, j] = Y_y, Y_y, yy
        self.pairs[rows, j], self.pairs[rows, m + j] = s, y
        P[rows, j] = np.einsum("an,an->a", s, g[rows])
        P[rows, m + j] = np.einsum("an,an->a", y, g[rows])
        self.held[rows, j] = keep
        self.gamma[rows] = np.where(keep, sy / np.maximum(yy, 1e-30), self.gamma[rows])
        self.slot[rows] = (j + 1) % m
        self.staged[rows] = False

    def direction(self, rows: NDArray[np.int_], g: Array) -> Array:
        """-H g (r, n) for problems ``rows`` (g (a, n) every problem's gradient), H a
        problem's L-BFGS inverse Hessian (the identity when its memory is empty) with its
        staged pair added, by the compact form:

            H g = gamma g + S p - gamma Y v,  v = R^-1 S^T g,
            p = R^-T ((D + gamma Y^T Y) v - gamma Y^T g),

        with R the upper triangle of S^T Y in the order the pairs were made, and D its
        diagonal. A slot without a pair gets a 1 on R's diagonal and zeros elsewhere,
        so it drops out. The products with the buffer run over every problem's memory
        (the rows not wanted are dropped), which costs what copying the rows out would.
        """
        m = self.held.shape[1]
        P = np.matmul(self.pairs, g[:, :, None])[..., 0]
        self._add_staged(P, g)
        held, SY, YY = self.held[rows], self.SY[rows], self.YY[rows]
        gamma = np.where(held.any(axis=1), self.gamma[rows], 1.0)[:, None]
        age = (np.arange(m)[None, :] - self.slot[rows][:, None]) % m  # 0 = the oldest slot
        R = np.where(age[:, :, None] <= age[:, None, :], SY, 0.0)
        R = np.where(np.eye(m, dtype=bool) & ~held[:, :, None], 1.0, R)
        Sg, Yg = P[rows, :m, None], P[rows, m:, None]
        v = np.linalg.solve(R, Sg)
        D = (np.diagonal(SY, axis1=1, axis2=2) * held)[..., None]
        p = np.linalg.solve(np.swapaxes(R, 1, 2), D * v + gamma[..., None] * (YY @ v - Yg))
        coef = np.zeros_like(P)
        coef[rows] = np.concatenate([p[..., 0], -gamma * v[..., 0]], axis=1)
        d = -(gamma * g[rows] + np.matmul(coef[:, None, :], self.pairs)[rows, 0])
        self.Pg[rows] = P[rows]
        # Y^T d = -(gamma Y^T g + Y^T S p - gamma Y^T Y v), and Y^T S = SY^T
        self.Yd[rows] = -(gamma[..., None] * (Yg - YY @ v) + np.swapaxes(SY, 1, 2) @ p)[..., 0]
        return d


def minimize(
    objective: Objective,
    x0: Array,
    *,
    max_iter: int,
    history: int = 10,
    c1: float = 1e-4,
    max_backtracks: int = 25,
) -> LbfgsResult:
    """Minimise k problems from x0 (k, n) until each meets its stopping rule or stalls.

    A problem stops when ``objective`` says it is done, after ``max_iter`` accepted steps,
    or when its line search fails twice in a row, the second after a restart from
    steepest descent. A line search fails after ``max_backtracks`` trials without the
    Armijo condition, or once its step is below 1e-12 (1 + |x|_inf) in every coordinate:
    a flat region, the limit of float precision, or a minimum on a ReLU kink, where
    every real step along the gradient raises the loss. The line search tries the unit
    step, then the minimum of the quadratic through the loss and slope at 0 and the loss
    at the rejected step, kept within a tenth and a half of it. A problem's first step, and its
    first after its memory was emptied, starts from min(1, 1 / |g|_1), as
    ``torch.optim.LBFGS`` does: with no curvature yet the gradient's scale is all there
    is. A curvature pair with s.y <= 1e-10 is not stored; a direction that is not
    downhill is replaced by steepest descent and the memory emptied.
    """
    k, n = x0.shape
    out_x = np.array(x0, dtype=np.float64)
    ids = np.arange(k)  # the problems still running, in the working arrays' row order
    loss, grad, done = objective(out_x, ids)
    out_loss, out_done = loss.copy(), done.copy()
    out_iter = np.zeros(k, dtype=np.int64)
    x = out_x.copy()
    memory = _Memory(k, history, n)
    iterations = np.zeros(k, dtype=np.int64)
    fails = np.zeros(k, dtype=np.int64)
    d, slope, t = np.zeros((k, n)), np.zeros(k), np.zeros(k)
    step_scale = np.zeros(k)  # |d|_inf of the current line search
    tries = np.zeros(k, dtype=np.int64)  # trials in the current line search
    searching = np.zeros(k, dtype=bool)  # in a line search; else it needs a direction
    running = ~done
    while True:
        if not running.all():  # write finished problems out, keep the others' rows
            end = ~running
            out_x[ids[end]], out_loss[ids[end]] = x[end], loss[end]
            out_done[ids[end]], out_iter[ids[end]] = done[end], iterations[end]
            if not running.any():
                break
            ids, x, loss, grad, done = (
                ids[running],
                x[running],
                loss[running],
                grad[running],
                done[running],
            )
            iterations, fails, tries = iterations[running], fails[running], tries[running]
            d, slope, t, searching = d[running], slope[running], t[running], searching[running]
            step_scale = step_scale[running]
            memory.keep(running)
            running = running[running]
        start = np.flatnonzero(~searching)
        if start.size:
            _start_line_search(memory, start, grad, d, slope, t)
            step_scale[start] = np.abs(d[start]).max(axis=1)
            tries[start] = 0
            searching[start] = True
        with np.errstate(over="ignore", invalid="ignore"):
            trial = x + t[:, None] * d
            f_t, g_t, done_t = objective(trial, ids)
            ok = np.isfinite(f_t) & (f_t <= loss + c1 * t * slope)
            tries += 1
            bad = np.flatnonzero(~ok)
            tr, sl = t[bad], slope[bad]
            guess = -sl * tr * tr / (2.0 * np.maximum(f_t[bad] - loss[bad] - sl * tr, 1e-30))
            guess = np.where(np.isfinite(guess), guess, 0.5 * tr)
            t[bad] = np.clip(guess, 0.1 * tr, 0.5 * tr)
        # a line search ends as failed after max_backtracks trials, or once its step is
        # too short to change x in float64 (then an accepted trial would be rounding
        # noise: at a ReLU kink every real step along -g raises the loss, and such
        # problems made thousands of 1e-15 steps, half the evaluations of a hard fit)
        short = np.zeros_like(ok)
        short[bad] = t[bad] * step_scale[bad] <= _MIN_STEP * (1.0 + np.abs(x[bad]).max(axis=1))
        moved = np.flatnonzero(ok)
        failed = np.flatnonzero(~ok & ((tries >= max_backtracks) | short))
        if moved.size:
            memory.stage(moved, trial - x, g_t - grad, t)
            x[moved], loss[moved], grad[moved], done[moved] = (
                trial[moved],
                f_t[moved],
                g_t[moved],
                done_t[moved],
            )
            iterations[moved] += 1
            fails[moved] = 0
        if failed.size:  # start the next line search from steepest descent
            memory.forget(failed)
            fails[failed] += 1
        ended = np.concatenate([moved, failed])
        searching[ended] = False
        running[ended] = ~done[ended] & (iterations[ended] < max_iter) & (fails[ended] < 2)
    return LbfgsResult(out_x, out_loss, out_done, out_iter)


def _start_line_search(
    memory: _Memory, rows: NDArray[np.int_], grad: Array, d: Array, slope: Array, t: Array
) -> None:
    """Write the direction, slope and first step of problems ``rows`` into d, slope and t."""
    g = grad[rows]
    direction = memory.direction(rows, grad)
    dg = np.einsum("an,an->a", g, direction)
    uphill = ~(dg < 0)  # also NaN: fall back to steepest descent, forget curvature
    if uphill.any():
        direction[uphill] = -g[uphill]
        dg[uphill] = -np.einsum("an,an->a", g[uphill], g[uphill])
        memory.forget(rows[uphill])
    fresh = ~memory.held[rows].any(axis=1)
    d[rows], slope[rows] = direction, dg
    t[rows] = np.where(fresh, np.minimum(1.0, 1.0 / np.maximum(np.abs(g).sum(axis=1), 1e-12)), 1.0)
