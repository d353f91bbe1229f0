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

Arithmetic is per row of a (k, n) parameter matrix: no quantity mixes two problems, so
a problem's result is the same whatever else shares its batch, up to floating-point
differences in the caller's batched kernels.

It is written in numpy, not torch: each iteration is a few dozen operations on arrays of
a few thousand numbers, where a torch call's overhead (several microseconds) was most of
the cost; numpy's is about one.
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
    or when its line search fails twice in a row, the second from steepest descent. A line
    search fails after ``max_backtracks`` trials without the Armijo condition, or once its
    next step would be below 1e-12 (1 + |x|_inf) in every coordinate: a flat region, the
    limit of float precision, or a minimum on a ReLU kink, where every real step along the
    gradient raises the loss. The line search backtracks from the unit step to the minimum
    of the quadratic through the loss and slope at 0 and the loss at the rejected step,
    kept within a tenth and a half of it. The first step of a problem, or the first after
    its memory was reset, starts from min(1, 1 / |g|_1), as ``torch.optim.LBFGS`` does,
    since with no curvature yet the gradient's scale is all there is. A curvature pair
    with s·y <= 1e-10 is not stored.
    """
    k, n = x0.shape
    out_x = np.array(x0, dtype=np.float64)
    ids = np.arange(k)  # the problems still running, in the working arrays' row order
    loss, grad, done = objective(out_x, ids)
    out_loss, out_done = loss.copy(), done.copy()
    out_iter = np.zeros(k, dtype=np.int64)
    x = out_x.copy()
    S = np.zeros((history, k, n))
    Y = np.zeros((history, k, n))
    rho = np.zeros((history, k))  # 0 marks an empty or discarded slot
    gamma = np.ones(k)  # initial Hessian scale s·y / y·y of the last pair
    stored = np.zeros(k, dtype=np.int64)  # pairs held, to know when memory is empty
    iterations = np.zeros(k, dtype=np.int64)
    fails = np.zeros(k, dtype=np.int64)
    running = ~done
    slot = 0
    while True:
        if not running.all():  # write finished problems out, keep the others' rows
            end = ~running
            out_x[ids[end]], out_loss[ids[end]] = x[end], loss[end]
            out_done[ids[end]], out_iter[ids[end]] = done[end], iterations[end]
            if not running.any():
                break
            ids, x, loss, grad = ids[running], x[running], loss[running], grad[running]
            done, S, Y, rho = done[running], S[:, running], Y[:, running], rho[:, running]
            gamma, stored = gamma[running], stored[running]
            iterations, fails = iterations[running], fails[running]
        fresh = stored == 0
        d = -_two_loop(grad, S, Y, rho, np.where(fresh, 1.0, gamma), slot)
        slope = np.einsum("ij,ij->i", grad, d)
        uphill = ~(slope < 0)  # also NaN: fall back to steepest descent, forget curvature
        if uphill.any():
            d[uphill] = -grad[uphill]
            slope[uphill] = -np.einsum("ij,ij->i", grad[uphill], grad[uphill])
            rho[:, uphill] = 0.0
            stored[uphill] = 0
            fresh = fresh | uphill
        t = np.where(fresh, np.minimum(1.0, 1.0 / np.maximum(np.abs(grad).sum(axis=1), 1e-12)), 1.0)
        new_x, new_loss, new_grad, new_done = x.copy(), loss.copy(), grad.copy(), done.copy()
        pending = np.ones(ids.shape[0], dtype=bool)
        step_scale = np.abs(d).max(axis=1)
        x_scale = 1.0 + np.abs(x).max(axis=1)
        rows = np.arange(ids.shape[0])
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(max_backtracks):
                trial = x[rows] + t[rows, None] * d[rows]
                f_t, g_t, done_t = objective(trial, ids[rows])
                ok = np.isfinite(f_t) & (f_t <= loss[rows] + c1 * t[rows] * slope[rows])
                accepted = rows[ok]
                new_x[accepted], new_loss[accepted] = trial[ok], f_t[ok]
                new_grad[accepted], new_done[accepted] = g_t[ok], done_t[ok]
                pending[accepted] = False
                rows, f_bad = rows[~ok], f_t[~ok]
                if rows.size == 0:
                    break
                # the minimum of the quadratic through f(0), f'(0) and f(t), kept within
                # [0.1 t, 0.5 t] (halving where f(t) is not finite)
                tr, sl = t[rows], slope[rows]
                guess = -sl * tr * tr / (2.0 * np.maximum(f_bad - loss[rows] - sl * tr, 1e-30))
                guess = np.where(np.isfinite(guess), guess, 0.5 * tr)
                t[rows] = np.clip(guess, 0.1 * tr, 0.5 * tr)
                # a step too short to change x in float64 fails the line search: an
                # accepted trial would be rounding noise (at a minimum on a ReLU kink,
                # where every real step along -g raises the loss, members used to take
                # 1e-15 steps so accepted until the iteration cap)
                rows = rows[t[rows] * step_scale[rows] > _MIN_STEP * x_scale[rows]]
                if rows.size == 0:
                    break
        moved = ~pending
        s = new_x - x
        y = new_grad - grad
        sy = np.einsum("ij,ij->i", s, y)
        keep = moved & (sy > 1e-10)
        S[slot], Y[slot] = s, y
        rho[slot] = np.where(keep, 1.0 / np.where(keep, sy, 1.0), 0.0)
        yy = np.maximum(np.einsum("ij,ij->i", y, y), 1e-30)
        gamma = np.where(keep, sy / yy, gamma)
        stored = np.where(keep, np.minimum(stored + 1, history), stored)
        slot = (slot + 1) % history
        x, loss, grad, done = new_x, new_loss, new_grad, new_done
        iterations += moved
        fails = np.where(moved, 0, fails + 1)
        rho[:, pending] = 0.0  # a failed line search: start the next from steepest descent
        stored[pending] = 0
        running = ~done & (iterations < max_iter) & (fails < 2)
    return LbfgsResult(out_x, out_loss, out_done, out_iter)


def _two_loop(g: Array, S: Array, Y: Array, rho: Array, gamma: Array, slot: int) -> Array:
    """H g for each row of g (a, n), by the L-BFGS two-loop recursion over the ring
    buffers S, Y (m, a, n); ``slot`` is where the next pair goes, so slot - 1 is the newest.
    An empty slot has rho 0 and changes nothing."""
    m = S.shape[0]
    order = [(slot - 1 - i) % m for i in range(m)]  # newest first
    q = g.copy()
    alphas = []
    for j in order:
        a = rho[j] * np.einsum("ij,ij->i", S[j], q)
        q -= a[:, None] * Y[j]
        alphas.append(a)
    r = gamma[:, None] * q
    for j, a in zip(reversed(order), reversed(alphas), strict=True):
        b = rho[j] * np.einsum("ij,ij->i", Y[j], r)
        r += S[j] * (a - b)[:, None]
    return r
