"""The paper's neural predicate classifiers: an ensemble of MLPs, and a single MLP.

Each member is an MLP (two hidden layers of 32, ReLU, a sigmoid output) with its weights
and biases drawn from N(0, 1): the paper's wide initialisation, which makes members
disagree where the data leave room (the authors' code keeps torch's small default biases;
in a run here with those, the solved count collapsed once, from 38 to 7 of 50). The
price is that some members fail to train, so failures are detected and retried with
fresh weights (see :meth:`MLPEnsemble.fit`).

Two choices where the paper is silent decide how fast the active loop learns and how well
the learned predicates generalise (measured in docs/results.md and docs/architecture.md):

* balancing (``common_per_rare``): with a number r, each member trains on every example
  of the rarer class and on up to r times as many of the other class, drawn with the
  member's own seed (the authors' code balances 1:1). The default, None, trains every
  member on every row. For a sparse predicate such
  as Blocks' ``On`` (a tenth of its pairs true) r = 3 left each member a third of the
  negatives, and the members learned the ``clear`` bits as a shortcut that fails on
  5-6-block scenes (trained on every atom of 20 demonstrations: 89 wrong ``On`` atoms of
  5,720 against 1 with every row). In PickPlace1D's ``main`` runs the common class is
  rarely more than three times the rare one, so r = 3 took nearly every row there anyway
  (seed 0, 60 transitions: 47/50 with r = 3, 48/50 with every row).
* resampling (``bootstrap``, on by default): each member trains on a
  bootstrap resample of its rows (Breiman's bagging), so members also differ in the data
  they saw, not only in their initial weights. Fitted to the per-row tolerance on every
  row, members agree wherever the rows push them the same way, right or wrong: Blocks
  ``main`` seed 2 never asked about ``On`` for two blocks two levels apart (0 of 945
  ``On`` labels), because every member called such pairs true; its learned ``On`` kept
  234 false positives and it solved 17/50 at 1,000 transitions. With bootstrap members,
  94% of those pairs were above the query threshold at 150 labels (against 15%), and the
  same seed solved 49-50 of 50 from 400 transitions on. The price is queries: a member is
  unsure of the rows out of its bag, so more atoms pass the threshold (docs/results.md, "Bootstrap
  members").
* scaling (``min_scale``): a column is shifted by its minimum and divided by its range
  only where the range exceeds ``min_scale`` (1): small-range columns (widths, flags) are
  not stretched to [0, 1], so the random first layer does not weigh them like poses.
  Stretching every column (``min_scale = 0``) cost PickPlace1D dearly (seed 0: 2/50
  solved at 15 transitions instead of 45). The relational columns of a predicate with two
  arguments of one type are stretched before they get here
  (:class:`apl.learning.features.RelationalScaling`).
* relational columns (``relational``): with True (the default) a predicate with two
  arguments of one type (Blocks' ``On``) gets, after its arguments' features, their
  differences (:mod:`apl.learning.features`), which the ensemble learns ``On`` from on
  5-6-block scenes (docs/domains.md); with False it gets the concatenated argument
  features only, as the paper and the authors' code do. The option is read where the
  inputs are built (``RelationalScaling``); the ensemble itself fits whatever columns it
  is given.

Members are trained together: their weights are stacked into (k, ...) arrays and one
batched matmul per layer runs every member's forward pass (numpy's under L-BFGS, the
default, ``torch.baddbmm`` under Adam). The loss is the sum of the members' mean binary
cross-entropies, so each member's gradient is exactly its own, and Adam, being elementwise,
then updates each member as if it were trained alone: the batched ensemble computes what a
loop over members computes, only faster, up to rounding. Batched kernels round differently
for different batch sizes, and a fit amplifies that, so a member's final weights depend on
how many members share its batch (docs/notes/2026-12-17-performance-s08-stop-at-a-kink.md):
changing the batching is a change of results. How many members share a batch depends on the
data: about 10,000 rows x members per batch (``batch_rows``), so all ten for PickPlace1D's
few hundred examples. Past that the activations outgrow the CPU cache and one big batch is
slower than a loop; measured (CPU ms per step of all ten members, best of 3): 500 rows:
loop 5.6, batches of 10: 1.6; 2,000 rows: loop 10.1, of 5: 5.4, of 10: 7.6; 5,000 rows:
loop 18.8, of 2: 13.3, of 10: 24.3. See bench/classifiers.py. A fit whose members hold more
than ``split_rows`` (200) rows each is cut into at least two batches, which ``n_jobs``
processes train at once (:func:`apl.background.share`): late in a PickPlace1D run every
``Covers`` fit runs to the iteration cap, and this is what the second core can take of it
(docs/notes/2026-12-18-performance-s15-shared-fit.md). Smaller fits stay one batch, since a
fork costs more than half of them.

Training is full batch.
The sigmoid is folded into the loss (``binary_cross_entropy_with_logits``), which is the
same function, computed without overflow for the large logits N(0, 1) weights produce.
"""

from __future__ import annotations

import itertools
import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from apl.background import share
from apl.learning import mlp
from apl.learning.classifier import FloatArray
from apl.learning.features import column_scaling
from apl.learning.lbfgs import minimize
from apl.learning.threads import single_thread
from apl.plugins.classifiers.estimator import BinaryClassifier

log = logging.getLogger(__name__)

Params = list[torch.Tensor]

#: the optimisers ``MLPEnsemble(solver=...)`` accepts, with their default iteration caps
DEFAULT_MAX_ITER = {"lbfgs": 400, "adam": 4000}
SOLVERS = tuple(DEFAULT_MAX_ITER)

#: training steps between two looks at the members' losses (see MLPEnsemble._train)
_CHECK_EVERY = 50


_INT, _NUMBER = (Integral, "an int"), (Real, "a number")
#: the numeric options and the type each must have (``check_params``)
_OPTION_TYPES: dict[str, tuple[type, str]] = {
    **dict.fromkeys(
        (
            "random_state",
            "n_members",
            "max_tries",
            "warm_iter",
            "history",
            "batch_rows",
            "patience",
            "max_iter",
            "split_rows",
            "n_jobs",
        ),
        _INT,
    ),
    **dict.fromkeys(
        (
            "learning_rate",
            "min_improvement",
            "tol",
            "fail_loss",
            "fail_gap",
            "min_scale",
            "common_per_rare",
        ),
        _NUMBER,
    ),
}
#: the options whose None means "the default rule" (the solver's cap, no subsampling)
_MAY_BE_NONE = frozenset({"max_iter", "common_per_rare"})


class MLPEnsemble(BinaryClassifier):
    """k MLPs trained together; P(true) is the mean of the members' probabilities.

    A scikit-learn classifier (:class:`~apl.plugins.classifiers.estimator.BinaryClassifier`):
    the constructor stores its arguments as given and nothing else, so ``clone``,
    ``get_params`` and ``set_params`` work, and ``fit`` validates them
    (:meth:`check_params`), as scikit-learn's rule is. ``random_state`` (an int) seeds the
    members; apl gives each predicate's classifier its own.

    Hyperparameters (defaults chosen on PickPlace1D's expert-labelled demonstration states):

    * ``solver``: ``"lbfgs"`` (default), each member its own L-BFGS
      (:mod:`apl.learning.lbfgs`), or ``"adam"``, full-batch Adam at ``learning_rate``.
      On the Covers training set of a 400-transition run (261 rows) Adam's 4,000 steps
      (4-5 s) left a mean training loss of 0.19 and a balanced held-out accuracy of 0.88;
      L-BFGS reached 0.95-0.97 in 400 iterations (1.3 s) and 0.995-0.999 in 1,000
      (docs/performance.md). ``history``: the L-BFGS memory, in curvature pairs (30
      pairs fit PickPlace1D's ``Covers`` faster, but Blocks' ``On``, trained on every atom
      of 20 demonstrations, then got 43 atoms of 5,720 scenes wrong instead of 3).
    * ``max_iter``: the solver's iteration cap; None takes the solver's default
      (``DEFAULT_MAX_ITER``: Adam 4,000 steps, L-BFGS 400 iterations). 400, not 1,000:
      late in a PickPlace1D run the active learner's ``Covers`` rows crowd the class
      boundary, no member meets ``tol``, and every fit ran to the cap (666 rows: 4.5 s
      CPU at 1,000, 2.2 s at 400, held-out accuracy 1.0 either way;
      docs/notes/2026-12-18-performance-s13-protocol-runs-cap-400.md). The paper's
      100,000 Adam steps take minutes per retraining on two cores.
    * ``tol``: stop once every member's loss on every one of its training rows is below
      this: each member then gives every example in its bag a probability within
      1 - exp(-tol) of its label, so where every member saw an example the ensemble's
      entropy stays below the query policy's alpha (0.005 nats: p > 0.995, entropy <
      0.034 nats); an example out of some bags can stay uncertain. Fits of predicates
      that are easy to separate stop after a few hundred steps. A looser rule, mean
      loss below 0.01, left members so unsure of easy examples that the entropy policy
      asked about Holding twice as often. 0 turns the rule off, as the authors' code
      has it: a fit then runs to ``max_iter`` or ``patience``.
    * ``patience`` / ``min_improvement``: stop once no member's loss has fallen by more
      than ``min_improvement`` for ``patience`` steps.
    * ``common_per_rare``, ``bootstrap``, ``min_scale`` and ``relational``: see the
      module's docstring.
    * ``max_tries``: attempts per member, fresh weights each time, before it is dropped.
    * ``fail_loss`` / ``fail_gap``: a member has failed to train when its final mean loss
      is NaN, when it predicts one class for every example of a two-class training set
      (dead ReLUs, the usual failure of N(0, 1) weights), or when its loss is above
      ``fail_loss`` (0.5 nats: not clearly better than a coin's ln 2 = 0.69) *and* more
      than ``fail_gap`` (0.1 nats) above the ensemble's best member. The gap is there for
      noisy labels: an expert who flips a fifth of its answers puts the best loss a member
      can reach without memorising at H(0.2) = 0.500 nats, so the threshold alone failed
      members that had fitted as well as the data allow (PickPlace1D, label noise 0.2,
      entropy seed 1: 29 fits from 670 transitions on retried a ``Covers`` member five
      times and dropped it at losses of 0.501-0.508 while its peers sat at 0.48-0.50).
      Members of one ensemble see the same data, so the best one measures what the data
      allow; their bootstrap bags and their memorising still spread them (up to 0.083
      nats among ten members on 1,000 rows with a quarter of the labels flipped), hence
      0.1. The rule differs from the threshold's alone only where the best member's loss
      is above 0.4; ``fail_gap = -inf`` restores the threshold alone.
    * ``batch_rows``: members are trained in batches of about ``batch_rows`` / n members
      (n training rows), which keeps a batch's activations near the CPU cache's size.
      Like every change of batching, it changes the result by rounding (see above).
    * ``split_rows`` / ``n_jobs``: a fit whose members hold more than ``split_rows``
      rows each is trained in at least two batches, shared by ``n_jobs`` processes
      (this one and forked children). ``n_jobs`` changes the speed only, never the
      result: each batch is computed the same way wherever it runs.
    * ``warm_start`` / ``warm_iter`` (scikit-learn's ``warm_start``): fitting an already
      fitted ensemble again continues from its weights (re-expressed for the new data's
      input range) for at most ``warm_iter`` steps, instead of training from scratch;
      if any member then fails the checks below, the fit starts over from scratch. The
      learner passes the previous retraining's classifier on (the paper's missing
      "incremental learning"). Off by default: the paper retrains from scratch, and a
      warm model depends on the history of fits, so a resumed run, which retrains once
      from its checkpoint's data, no longer continues exactly as the stopped one would.
    """

    def __init__(
        self,
        n_members: int = 10,
        hidden: Sequence[int] = (32, 32),
        learning_rate: float = 1e-3,
        max_iter: int | None = None,
        patience: int = 500,
        min_improvement: float = 1e-4,
        tol: float = 0.005,
        max_tries: int = 5,
        fail_loss: float = 0.5,
        fail_gap: float = 0.1,
        batch_rows: int = 10_000,
        split_rows: int = 200,
        n_jobs: int = 2,
        warm_start: bool = False,
        warm_iter: int = 1000,
        solver: str = "lbfgs",
        history: int = 10,
        common_per_rare: float | None = None,
        bootstrap: bool = True,
        min_scale: float = 1.0,
        relational: bool = True,
        random_state: int = 0,
    ) -> None:
        self.n_members = n_members
        self.hidden = hidden
        self.learning_rate = learning_rate
        self.max_iter = max_iter
        self.patience = patience
        self.min_improvement = min_improvement
        self.tol = tol
        self.max_tries = max_tries
        self.fail_loss = fail_loss
        self.fail_gap = fail_gap
        self.batch_rows = batch_rows
        self.split_rows = split_rows
        self.n_jobs = n_jobs
        self.warm_start = warm_start
        self.warm_iter = warm_iter
        self.solver = solver
        self.history = history
        self.common_per_rare = common_per_rare
        self.bootstrap = bootstrap
        self.min_scale = min_scale
        self.relational = relational
        self.random_state = random_state

    def check_params(self) -> None:
        """Refuse hyperparameters no fit could use, naming the first one wrong.

        ``fit`` calls it first; apl also calls it on the instance it builds before a run
        starts (:func:`apl.learning.classifier.classifier_factory`), so a config's bad
        options stop the run before any work, though the constructor, as scikit-learn
        requires of it, takes any value.
        """
        for name, (kind, what) in _OPTION_TYPES.items():
            value = getattr(self, name)
            if value is None and name in _MAY_BE_NONE:
                continue
            if isinstance(value, bool) or not isinstance(value, kind):
                raise ValueError(f"{name} must be {what}, got {value!r}")
        for name in ("warm_start", "bootstrap", "relational"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        if min(self.n_members, self.max_tries, self._max_iter(), self.warm_iter) < 1:
            raise ValueError("n_members, max_tries, max_iter and warm_iter must be at least 1")
        widths = self.hidden if isinstance(self.hidden, list | tuple) else ()
        if not widths or not all(isinstance(h, int) and h >= 1 for h in widths):
            raise ValueError(f"hidden must list layer widths >= 1, got {self.hidden!r}")
        if min(self.history, self.batch_rows, self.n_jobs) < 1 or self.split_rows < 0:
            raise ValueError("history, batch_rows and n_jobs must be at least 1, split_rows >= 0")
        if not 0 <= self.tol < math.inf:
            raise ValueError(f"tol must be >= 0, got {self.tol}")
        for name in ("learning_rate", "min_scale"):  # a zero learning rate: no learning
            if not 0 <= getattr(self, name) < math.inf:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.common_per_rare is not None and not self.common_per_rare > 0:
            raise ValueError(f"common_per_rare must be > 0 or None, got {self.common_per_rare}")
        for name in ("fail_loss", "fail_gap"):  # -inf and inf are meaningful; NaN is not
            if math.isnan(getattr(self, name)):
                raise ValueError(f"{name} must be a number or -inf/inf, got NaN")

    def fit(self, X: ArrayLike, y: ArrayLike) -> MLPEnsemble:
        """Train every member; retry failed ones with fresh weights; drop hopeless ones.

        Member i's first attempt uses seed ``random_state + i`` (as the authors' code
        does); its attempt t uses ``random_state + i + t * n_members``, so results depend
        on ``random_state`` only.
        """
        self.check_params()
        fitted_width = getattr(self, "n_features_in_", None)
        data, labels = self._fit_data(X, y)
        if (
            self.warm_start
            and hasattr(self, "params_")
            and fitted_width == data.shape[1]
            and self._continue(data, labels)
        ):
            return self
        self.low_, self.scale_ = column_scaling(data, self.min_scale)
        rows = self._distinct(data, labels)
        with single_thread():
            members: dict[int, Params] = {}
            losses = np.full(self.n_members, np.inf)
            why: dict[int, str] = {}  # the kept attempt's failure, for the warning
            todo = list(range(self.n_members))
            self.n_iter_ = 0  # Adam steps, retries included (scikit-learn's n_iter_)
            for attempt in range(self.max_tries):
                kept = np.delete(losses, todo)
                params, loss, failure = self._attempt(todo, attempt, rows, kept)
                for j, i in enumerate(todo):
                    if i not in members or not failure[j] or loss[j] < losses[i]:
                        losses[i] = loss[j]
                        why[i] = str(failure[j])
                        members[i] = [p[j : j + 1].detach().clone() for p in params]
                todo = [i for j, i in enumerate(todo) if failure[j]]
                if not todo:
                    break
        keep = [i for i in range(self.n_members) if i not in todo]
        if todo:
            log.warning(
                "MLP ensemble: member(s) %s failed to train in %d tries (final loss %s: %s); %s",
                todo,
                self.max_tries,
                np.round(losses[todo], 3).tolist(),
                "; ".join(sorted({why[i] for i in todo})),
                f"dropped, {len(keep)} of {self.n_members} members remain"
                if keep
                else "all failed: keeping the one with the lowest loss",
            )
        keep = keep or [int(np.argmin(losses))]
        self.params_ = [torch.cat(group) for group in zip(*(members[i] for i in keep), strict=True)]
        self.weights_ = [p.double().numpy() for p in self.params_]
        self.train_loss_ = losses[keep]
        return self

    def _max_iter(self) -> int:
        return self.max_iter if self.max_iter is not None else DEFAULT_MAX_ITER[self.solver]

    def _continue(self, X: FloatArray, y: NDArray[np.int_]) -> bool:
        """Warm start: train the current members further; False (and nothing changed)
        when one of them then fails, so the caller trains from scratch instead.

        The new data's range renormalises the inputs, and the first layer is rewritten so
        that each member computes exactly the function it did (x_old = x_new * r + c, so
        W' = diag(r) W and b' = b + c W): the first fit may have seen a handful of rows,
        whose range would leave later inputs far outside [0, 1].
        """
        low, scale = column_scaling(X, self.min_scale)
        ratio = torch.as_tensor(scale / self.scale_, dtype=torch.float32)
        shift = torch.as_tensor((low - self.low_) / self.scale_, dtype=torch.float32)
        with single_thread():
            weight, bias, *rest = (p.clone() for p in self.params_)
            start = [ratio[None, :, None] * weight, bias + (shift @ weight)[:, None, :], *rest]
            old = (self.low_, self.scale_)
            self.low_, self.scale_ = low, scale
            rows = self._distinct(X, y)
            seeds = [self.random_state + i for i in range(weight.shape[0])]
            Xs, ys, ws = _held_rows(*rows.members(seeds))
            params, steps = self._train(start, Xs, ys, ws, self.warm_iter)
            losses, failure = self._assess(params, Xs, ys, ws)
        if (failure != "").any():
            self.low_, self.scale_ = old
            return False
        self.n_iter_ = steps
        self.params_ = params
        self.weights_ = [p.double().numpy() for p in params]
        self.train_loss_ = losses
        return True

    def _attempt(
        self, todo: list[int], attempt: int, rows: _Rows, kept: NDArray[np.float64]
    ) -> tuple[Params, NDArray[np.float64], NDArray[np.str_]]:
        """Train fresh weights for members ``todo``, batch by batch; their losses and
        why each failed, as :meth:`_assess` gives them (``kept``: the losses of the
        members that passed earlier attempts)."""
        seeds = [self.random_state + i + attempt * self.n_members for i in todo]
        Xs, ys, ws = _held_rows(*rows.members(seeds))

        def batch(part: slice) -> Callable[[], tuple[Params, int]]:
            def train() -> tuple[Params, int]:
                init = self._init(seeds[part])
                return self._train(init, Xs[part], ys[part], ws[part], self._max_iter())

            return train

        trained = share(
            [batch(part) for part in self._batches(len(todo), Xs.shape[1])],
            self.n_jobs,
            _params_to_json,
            _params_from_json,
        )
        self.n_iter_ += max(steps for _, steps in trained)
        stacked = [
            torch.cat(group) for group in zip(*(params for params, _ in trained), strict=True)
        ]
        return stacked, *self._assess(stacked, Xs, ys, ws, kept)

    def _batches(self, k: int, rows: int) -> list[slice]:
        """The batches of the k members to train, each holding ``rows`` rows: about
        ``batch_rows`` rows x members per batch, and at least two batches once ``rows``
        exceeds ``split_rows``, so that ``n_jobs`` processes can share a large fit."""
        size = max(1, self.batch_rows // rows)
        if rows > self.split_rows:
            size = min(size, math.ceil(k / 2))
        return [slice(start, start + size) for start in range(0, k, size)]

    def _distinct(self, X: FloatArray, y: NDArray[np.int_]) -> _Rows:
        """The training set as its distinct labelled rows, scaled, with each row's place."""
        labels = np.asarray(y).reshape(-1, 1).astype(np.float64)
        unique, inverse = np.unique(np.hstack([X, labels]), axis=0, return_inverse=True)
        return _Rows(
            self._tensor(unique[:, :-1]),
            torch.as_tensor(unique[:, -1], dtype=torch.float32),
            inverse.reshape(-1),
            labels[:, 0] > 0.5,
            self.common_per_rare,
            self.bootstrap,
        )

    def member_proba(self, X: ArrayLike) -> FloatArray:
        """Shape (k, n): each member's P(``classes_[1]``), P(true) for apl's 0/1 labels."""
        rows = self._rows(X)
        # numpy, not torch: prediction is called once per state with a handful of rows
        # (abstraction in lookahead and refinement), where torch's per-call overhead is
        # most of the cost; numpy's matmuls take a quarter of the time (bench/full_run.py)
        W = self.weights_
        h = ((rows - self.low_) / self.scale_)[None]
        for layer in range(0, len(W) - 2, 2):
            h = np.maximum(h @ W[layer] + W[layer + 1], 0.0)
        logits = (h @ W[-2] + W[-1])[..., 0]
        out: FloatArray = 0.5 * (1.0 + np.tanh(0.5 * logits))  # sigmoid, overflow-free
        return out

    def predict_proba(self, X: ArrayLike) -> FloatArray:
        """Shape (n, 2): 1 - p and p, p being the members' mean P(``classes_[1]``)."""
        p = self.member_proba(X).mean(axis=0)
        return np.stack([1.0 - p, p], axis=1)

    def _tensor(self, X: FloatArray) -> torch.Tensor:
        return torch.as_tensor((X - self.low_) / self.scale_, dtype=torch.float32)

    def _init(self, seeds: Sequence[int]) -> Params:
        """Stacked (k, ...) weights and biases, member j drawn from N(0, 1) with seeds[j]."""
        sizes = [self.n_features_in_, *self.hidden, 1]
        per_member: list[Params] = []
        for s in seeds:
            gen = torch.Generator().manual_seed(s)
            tensors: Params = []
            for fan_in, fan_out in itertools.pairwise(sizes):
                tensors.append(torch.randn(fan_in, fan_out, generator=gen))
                tensors.append(torch.randn(1, fan_out, generator=gen))
            per_member.append(tensors)
        return [torch.stack(group) for group in zip(*per_member, strict=True)]

    @staticmethod
    def _forward(params: Params, X: torch.Tensor) -> torch.Tensor:
        """Logits (k, r) of members' rows X (k, r, d): one baddbmm per layer for all k."""
        h = X
        for layer in range(0, len(params) - 2, 2):
            h = torch.relu(torch.baddbmm(params[layer + 1], h, params[layer]))
        return torch.baddbmm(params[-1], h, params[-2]).squeeze(-1)

    def _member_losses(
        self, params: Params, X: torch.Tensor, y: torch.Tensor, w: torch.Tensor
    ) -> torch.Tensor:
        """Each member's mean binary cross-entropy on its own training rows: X (k, r, d) and
        y (k, r) the distinct rows, w (k, r) each row's share of the member's rows."""
        return (self._row_losses(params, X, y) * w).sum(dim=1)

    def _row_losses(self, params: Params, X: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
        """Binary cross-entropy of each member on each of its rows, shape (k, r)."""
        return torch.nn.functional.binary_cross_entropy_with_logits(
            self._forward(params, X), y, reduction="none"
        )

    def _train(
        self, params: Params, X: torch.Tensor, y: torch.Tensor, w: torch.Tensor, max_iter: int
    ) -> tuple[Params, int]:
        """Train stacked members with the chosen solver; their weights and the steps taken."""
        if self.solver == "lbfgs":
            return self._train_lbfgs(params, X, y, w, max_iter)
        return self._train_adam(params, X, y, w, max_iter)

    def _train_lbfgs(
        self, params: Params, X: torch.Tensor, y: torch.Tensor, w: torch.Tensor, max_iter: int
    ) -> tuple[Params, int]:
        """Per-member L-BFGS (:mod:`apl.learning.lbfgs`): each member its own curvature
        memory and line search, all evaluated in one batched pass; a member stops once its
        loss on every one of its rows is below ``tol``, or after ``max_iter`` iterations.

        The loss and its gradient come from :func:`_loss_and_grad`, the L-BFGS arithmetic
        from :func:`~apl.learning.lbfgs.minimize`, both numpy and float64: in float32 the
        line searches rejected more steps (on one Covers training set, 1,069 evaluations in
        300 iterations against 711).
        """
        shapes = [tuple(p.shape[1:]) for p in params]
        flat = torch.cat([p.reshape(p.shape[0], -1) for p in params], dim=1).double().numpy()
        X64, y64, w64 = X.double().numpy(), y.double().numpy(), w.numpy()
        used = w64 > 0

        def objective(
            x: NDArray[np.float64], idx: NDArray[np.int_]
        ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
            weights = w64[idx]
            rows, grad = _loss_and_grad(_unflatten(x, shapes), X64[idx], y64[idx], weights)
            worst = np.where(used[idx], rows, 0.0).max(axis=1)
            return (rows * weights).sum(axis=1), grad, worst < self.tol

        result = minimize(objective, flat, max_iter=max_iter, history=self.history)
        trained = [torch.as_tensor(p, dtype=torch.float32) for p in _unflatten(result.x, shapes)]
        return trained, int(result.iterations.max())

    def _train_adam(
        self, params: Params, X: torch.Tensor, y: torch.Tensor, w: torch.Tensor, max_iter: int
    ) -> tuple[Params, int]:
        """Full-batch Adam until ``max_iter`` steps, until every member's loss on every
        one of its rows is below ``tol``, or until none has improved by
        ``min_improvement`` for ``patience`` steps.

        The stopping rule looks at the losses every ``_CHECK_EVERY`` steps only: the
        per-row test is one more forward pass, which every step would double.
        """
        w = w.float()
        for p in params:
            p.requires_grad_(True)
        opt = torch.optim.Adam(params, lr=self.learning_rate, fused=True)
        best = np.full(params[0].shape[0], np.inf)
        improved_at = np.zeros(params[0].shape[0], dtype=np.int64)
        for step in range(1, max_iter + 1):
            opt.zero_grad(set_to_none=True)
            losses = self._member_losses(params, X, y, w)
            losses.sum().backward()
            opt.step()
            if step % _CHECK_EVERY == 0:
                current = losses.detach().numpy()
                improved = current < best - self.min_improvement
                best = np.where(improved, current, best)
                improved_at = np.where(improved, step, improved_at)
                if (step - improved_at).min() >= self.patience:
                    break
                with torch.no_grad():
                    rows = self._row_losses(params, X, y).masked_fill(w == 0, 0.0)
                    if float(rows.max()) < self.tol:
                        break
        return [p.detach() for p in params], step

    def _assess(
        self,
        params: Params,
        X: torch.Tensor,
        y: torch.Tensor,
        w: torch.Tensor,
        kept: ArrayLike = (),
    ) -> tuple[NDArray[np.float64], NDArray[np.str_]]:
        """Each member's final loss, and why it failed to train, "" where it did not
        (``kept``: the losses of the ensemble's other members, which count among the peers
        that ``fail_gap`` compares with; see the class's docstring). The reasons go into
        the warning about dropped members, so that a log says which rule dropped them."""
        used = (w > 0).numpy()
        with torch.no_grad():
            losses = self._member_losses(params, X, y, w).double().numpy()
            losses = np.nan_to_num(losses, nan=np.inf)
            predicted = (self._forward(params, X) > 0).numpy()
        one_class = ~((predicted & used).any(axis=1) & (~predicted & used).any(axis=1))
        labels = y.numpy() > 0.5
        two_classes = (labels & used).any(axis=1) & (~labels & used).any(axis=1)
        best = np.concatenate([losses, kept]).min()
        high = (losses > self.fail_loss) & (losses > best + self.fail_gap)
        why = np.full(len(losses), "", dtype=object)
        why[high] = f"loss above fail_loss and {best:.3f} + fail_gap"
        why[one_class & two_classes] = "one class predicted on a two-class bag"
        why[np.isinf(losses)] = "NaN or infinite loss"
        return losses, why.astype(str)


@dataclass(frozen=True)
class _Rows:
    """A training set as its distinct rows: a mean loss over n rows is the mean over the
    distinct ones weighted by how often each occurs, so training on the distinct rows
    gives the same loss and gradient at a fraction of the cost (the entropy policy asks
    about an atom in every state of an episode until the next retraining, and Ask All
    labels unchanged atoms again in every state: Blocks' ``On`` had 380 labels and 56
    distinct rows after two ``ask-all`` episodes, PickPlace1D's ``Covers`` 100 and 55
    after 100 ``main`` transitions).

    X (u, d) and y (u,) are the distinct scaled rows and labels, ``inverse`` (n,) the
    distinct row of each original row, ``labels`` (n,) the original labels.
    """

    X: torch.Tensor
    y: torch.Tensor
    inverse: NDArray[np.int_]
    labels: NDArray[np.bool_]
    common_per_rare: float | None
    bootstrap: bool

    def members(self, seeds: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Each member's training rows: (k, u, d) inputs, (k, u) labels and (k, u) weights,
        a member's weights being its rows' counts over its number of rows.

        With ``common_per_rare`` = r, a member trains on every example of the rarer
        class and on r times as many of the commoner class (all of them if there are
        fewer), drawn without replacement with the member's seed; r = 1 balances the
        classes, as the authors' code does. Members thus see different subsets, which
        makes them disagree away from the rare class's examples: the ensemble stays
        uncertain where few labels constrain it, instead of agreeing on the common
        class. With None, every member trains on every row.

        With ``bootstrap``, a member then trains on as many rows drawn with replacement
        from those (the same member's random generator, after the balancing draw), so
        about a third of them are out of its bag and the rest weigh 1, 2, 3... times.
        """
        labels = self.labels
        rare = labels if labels.sum() <= (~labels).sum() else ~labels
        rare_idx, common_idx = np.flatnonzero(rare), np.flatnonzero(~rare)
        n_common = None
        if self.common_per_rare is not None and rare_idx.size > 0:
            n_common = min(common_idx.size, math.ceil(self.common_per_rare * rare_idx.size))
        picks = []
        for seed in seeds:
            rng = np.random.default_rng(seed)
            pick = np.arange(labels.size)
            if n_common is not None:
                pick = np.concatenate([rare_idx, rng.choice(common_idx, n_common, replace=False)])
            if self.bootstrap:
                pick = rng.choice(pick, pick.size, replace=True)
            picks.append(pick)
        u = self.y.shape[0]
        counts = np.stack([np.bincount(self.inverse[p], minlength=u) / p.size for p in picks])
        k = len(seeds)
        return (
            self.X.expand(k, *self.X.shape),
            self.y.expand(k, u),
            torch.as_tensor(counts, dtype=torch.float64),
        )


def _held_rows(
    X: torch.Tensor, y: torch.Tensor, w: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The members' rows of :meth:`_Rows.members` less those of weight 0: (k, r, d),
    (k, r) and (k, r), member j's row i its i-th row of nonzero weight, padded to the
    longest with rows of weight 0.

    A bootstrap bag leaves about a third of the rows out, and a row of weight 0 adds
    nothing to a member's loss or gradient, yet computing it was a third of every
    training step (a Covers set of 666 rows: 6.8 CPU s for 400 L-BFGS iterations of 10
    members, 3.4-4.0 s with the rows dropped; bench/classifiers.py's data). Returned as
    given when no row has weight 0.
    """
    held = w > 0
    if bool(held.all()):
        return X, y, w
    # stable sort puts each member's held rows first, in their order; the padding is
    # rows out of the bag, whose weight is already 0
    longest = int(held.sum(dim=1).max())
    order = torch.argsort((~held).to(torch.int8), dim=1, stable=True)[:, :longest]
    rows = X.gather(1, order[..., None].expand(-1, -1, X.shape[-1]))
    return rows, y.gather(1, order), w.gather(1, order)


def _params_to_json(trained: tuple[Params, int]) -> list[Any]:
    """A batch's trained weights and steps as JSON, to leave a forked child (share())."""
    params, steps = trained
    return [[p.tolist() for p in params], steps]


def _params_from_json(message: list[Any]) -> tuple[Params, int]:
    """:func:`_params_to_json` undone: float32 survives the round trip exactly."""
    params, steps = message
    return [torch.tensor(p, dtype=torch.float32) for p in params], int(steps)


def _unflatten(x: NDArray[np.float64], shapes: Sequence[tuple[int, ...]]) -> list[FloatArray]:
    """Rows x (a, n) of flattened members back into stacked (a, ...) arrays of ``shapes``."""
    ends = np.cumsum([math.prod(shape) for shape in shapes])
    return [
        part.reshape(x.shape[0], *shape)
        for part, shape in zip(np.split(x, ends[:-1], axis=1), shapes, strict=True)
    ]


def _loss_and_grad(
    params: Sequence[FloatArray], X: FloatArray, y: FloatArray, w: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """Each member's binary cross-entropy on each of its rows (a, r), and the gradient of
    each member's loss, its rows' losses weighted by w (a, r), with respect to its
    flattened parameters (a, n).

    ``params`` alternate stacked weights (a, in, out) and biases (a, 1, out), the last
    layer's logits going through the sigmoid folded into the loss; hidden layers are ReLU.
    Written out by hand, in numpy (checked against torch's autograd in
    tests/test_fitting.py): for these small networks autograd's bookkeeping costs as much
    as the arithmetic, and numpy's float64 matmul of a stack of (r, 32) by (32, 32)
    matrices takes a third of ``torch.bmm``'s time
    (docs/notes/2026-12-21-performance-s19-numpy-fits.md).
    """
    hidden, out = mlp.forward(params, X)
    logits = out[..., 0]
    # log(1 + e^z) - y z, without overflow for the large logits of N(0, 1) weights
    rows = np.maximum(logits, 0.0) - logits * y + np.log1p(np.exp(-np.abs(logits)))
    delta = ((0.5 * (1.0 + np.tanh(0.5 * logits)) - y) * w)[..., None]
    grads = mlp.backward(params, hidden, delta)
    return rows, np.concatenate([g.reshape(g.shape[0], -1) for g in grads], axis=1)


def single_mlp(*, random_state: int = 0, **hyperparameters: Any) -> MLPEnsemble:
    """One MLP of the ensemble's shape (``n_members=1``): the paper's no-ensemble ablation.

    A function rather than a class, so that the estimator it returns is an ``MLPEnsemble``
    whose ``get_params`` include ``n_members=1``: ``clone`` and ``GridSearchCV`` keep the
    single member without a second class repeating the ensemble's signature. It names
    ``random_state`` so that apl seeds it by that name
    (:func:`apl.learning.classifier.seed_keyword`). It trains on every row unless told
    ``bootstrap=True``: with one member there is no disagreement for a resample to create.
    """
    if "n_members" in hyperparameters:
        raise TypeError("the single MLP has exactly one member; drop n_members")
    options = {"bootstrap": False, **hyperparameters}  # alone, a resample only loses rows
    return MLPEnsemble(n_members=1, random_state=random_state, **options)
