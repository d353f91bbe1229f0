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
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

#: objective(x, idx) -> (loss (a,), gradient (a, n), done (a,)) for the rows x (a, n) of
#: problems idx (a,): the loss and its gradient at x, and whether x meets the caller's
#: stopping rule (the ensemble's: every training row's loss below its tolerance)
Objective = Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor, torch.Tensor]]


@dataclass(frozen=True)
class LbfgsResult:
    """Where each problem ended, and how."""

    x: torch.Tensor  # (k, n) final parameters
    loss: torch.Tensor  # (k,) loss at x
    done: torch.Tensor  # (k,) whether x met the stopping rule
    iterations: torch.Tensor  # (k,) accepted steps taken


def minimize(
    objective: Objective,
    x0: torch.Tensor,
    *,
    max_iter: int,
    history: int = 10,
    c1: float = 1e-4,
    max_backtracks: int = 25,
) -> LbfgsResult:
    """Minimise k problems from x0 (k, n) until each meets its stopping rule or stalls.

    A problem stops when ``objective`` says it is done, after ``max_iter`` accepted steps,
    or when its line search fails twice in a row (no step along the steepest descent
    direction lowers its loss: a flat region or the limit of float precision). The line
    search backtracks (halving) from the unit step until the Armijo condition holds; the
    first step of a problem, or the first after its memory was reset, starts from
    min(1, 1 / |g|_1), as ``torch.optim.LBFGS`` does, since with no curvature yet the
    gradient's scale is all there is. A curvature pair with s·y <= 0 is not stored.
    """
    k, n = x0.shape
    x = x0.detach().clone()
    all_idx = torch.arange(k)
    loss, grad, done = objective(x, all_idx)
    S = torch.zeros(history, k, n, dtype=x.dtype)
    Y = torch.zeros(history, k, n, dtype=x.dtype)
    rho = torch.zeros(history, k, dtype=x.dtype)  # 0 marks an empty or discarded slot
    gamma = torch.ones(k, dtype=x.dtype)  # initial Hessian scale s·y / y·y of the last pair
    stored = torch.zeros(k, dtype=torch.long)  # pairs held, to know when memory is empty
    iterations = torch.zeros(k, dtype=torch.long)
    fails = torch.zeros(k, dtype=torch.long)
    active = ~done
    slot = 0
    while bool(active.any()):
        idx = all_idx[active]
        g = grad[idx]
        fresh = stored[idx] == 0
        scale = torch.where(fresh, 1.0, gamma[idx]).to(x.dtype)
        d = -_two_loop(g, S[:, idx], Y[:, idx], rho[:, idx], scale, slot)
        slope = (g * d).sum(dim=1)
        uphill = ~(slope < 0)  # also NaN: fall back to steepest descent, forget curvature
        if bool(uphill.any()):
            d[uphill] = -g[uphill]
            slope = torch.where(uphill, -(g * g).sum(dim=1), slope)
            forget = idx[uphill]
            rho[:, forget] = 0
            stored[forget] = 0
            fresh = fresh | uphill
        t = torch.where(
            fresh, torch.clamp(1.0 / g.abs().sum(dim=1).clamp_min(1e-12), max=1.0), 1.0
        ).to(x.dtype)
        new_x, new_loss, new_grad, new_done = (
            x[idx].clone(),
            loss[idx].clone(),
            g.clone(),
            done[idx],
        )
        pending = torch.ones(idx.shape[0], dtype=torch.bool)
        for _ in range(max_backtracks):
            p = pending.nonzero().squeeze(1)
            trial = x[idx[p]] + t[p, None] * d[p]
            f_t, g_t, done_t = objective(trial, idx[p])
            ok = torch.isfinite(f_t) & (f_t <= loss[idx[p]] + c1 * t[p] * slope[p])
            accepted = p[ok]
            new_x[accepted], new_loss[accepted] = trial[ok], f_t[ok]
            new_grad[accepted], new_done[accepted] = g_t[ok], done_t[ok]
            pending[accepted] = False
            if not bool(pending.any()):
                break
            t[pending] *= 0.5
        moved = ~pending
        s = new_x - x[idx]
        y = new_grad - g
        sy = (s * y).sum(dim=1)
        keep = moved & (sy > 1e-10)
        S[slot, idx], Y[slot, idx] = s, y
        rho[slot, idx] = torch.where(keep, 1.0 / torch.where(keep, sy, 1.0), 0.0)
        gamma[idx] = torch.where(keep, sy / (y * y).sum(dim=1).clamp_min(1e-30), gamma[idx])
        stored[idx] = torch.where(keep, torch.clamp(stored[idx] + 1, max=history), stored[idx])
        slot = (slot + 1) % history
        x[idx], loss[idx], grad[idx], done[idx] = new_x, new_loss, new_grad, new_done
        iterations[idx] += moved.long()
        fails[idx] = torch.where(moved, 0, fails[idx] + 1)
        lost = idx[pending]  # a failed line search: start the next one from steepest descent
        rho[:, lost] = 0
        stored[lost] = 0
        active = ~done & (iterations < max_iter) & (fails < 2)
    return LbfgsResult(x, loss, done, iterations)


def _two_loop(
    g: torch.Tensor,
    S: torch.Tensor,
    Y: torch.Tensor,
    rho: torch.Tensor,
    gamma: torch.Tensor,
    slot: int,
) -> torch.Tensor:
    """H g for each row of g (a, n), by the L-BFGS two-loop recursion over the ring
    buffers S, Y (m, a, n); ``slot`` is where the next pair goes, so slot - 1 is the newest.
    An empty slot has rho 0 and changes nothing."""
    m = S.shape[0]
    order = [(slot - 1 - i) % m for i in range(m)]  # newest first
    q = g.clone()
    alphas = []
    for j in order:
        a = rho[j] * (S[j] * q).sum(dim=1)
        q -= a[:, None] * Y[j]
        alphas.append(a)
    r = gamma[:, None] * q
    for j, a in zip(reversed(order), reversed(alphas), strict=True):
        b = rho[j] * (Y[j] * r).sum(dim=1)
        r += S[j] * (a - b)[:, None]
    return r
