"""How models are fitted: the ensemble's per-member L-BFGS, and warm-started samplers."""

from __future__ import annotations

import json

import numpy as np
import torch

from apl.domains.pickplace1d import PickPlace1D
from apl.learner import demonstrated_states
from apl.learning.dataset import Transition
from apl.learning.lbfgs import minimize
from apl.learning.operator_learning import learn_operators
from apl.learning.sampler_learning import (
    GaussianSampler,
    SamplerMemory,
    _network,
    _nll_and_grad,
    _stack,
    continue_sampler,
    fit_sampler,
    learn_samplers,
    signature,
)
from apl.plugins.classifiers.neural import MLPEnsemble, _held_rows, _loss_and_grad

SEED = 0


def _covers_atoms(domain: PickPlace1D, tasks: int, split: str) -> tuple[np.ndarray, np.ndarray]:
    """Every Covers atom of the states the demonstrations pass through, with its label."""
    from apl.abstraction import groundings
    from apl.domains.pickplace1d.world import COVERS

    covers = domain.expert_interpretation()[COVERS]
    X: list[np.ndarray] = []
    y: list[bool] = []
    for state in demonstrated_states(domain, split, tasks, SEED):
        combos = groundings(COVERS, state.objects)
        X += [state.vec(c) for c in combos]
        y += covers(state, combos).tolist()
    return np.stack(X), np.array(y, dtype=np.int64)


def test_lbfgs_minimises_independent_problems_each_to_its_own_optimum() -> None:
    """k quadratics of very different curvature, solved together: each reaches its own
    minimum, and one problem's conditioning does not slow or spoil another's."""
    scales = np.array([1.0, 100.0, 1e4])
    targets = np.array([[1.0, -2.0], [3.0, 0.5], [-1.0, 4.0]])

    def objective(x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        diff = x - targets[idx]
        weights = np.stack([np.ones(len(idx)), scales[idx]], axis=1)
        loss = 0.5 * (weights * diff**2).sum(axis=1)
        return loss, weights * diff, loss < 1e-12

    result = minimize(objective, np.zeros((3, 2)), max_iter=200)
    assert result.done.all()
    np.testing.assert_allclose(result.x, targets, atol=1e-5)
    alone = minimize(lambda x, i: objective(x, i + 2), np.zeros((1, 2)), max_iter=200)
    assert result.iterations[2] == alone.iterations[0]


def test_the_hand_written_gradient_is_autograds() -> None:
    """The ensemble's L-BFGS objective differentiates by hand; it must equal autograd."""
    ensemble = MLPEnsemble(hidden=(8, 5))
    ensemble.n_features_in_ = 4
    params = ensemble._init([1, 2, 3])
    gen = torch.Generator().manual_seed(0)
    X = torch.rand(3, 20, 4, generator=gen, dtype=torch.float64)
    y = (torch.rand(3, 20, generator=gen) > 0.5).double()
    w = torch.rand(3, 20, generator=gen, dtype=torch.float64)
    w /= w.sum(dim=1, keepdim=True)
    leaves = [p.double().requires_grad_() for p in params]
    ensemble._member_losses(leaves, X, y, w).sum().backward()
    expected = torch.cat([p.grad.reshape(3, -1) for p in leaves if p.grad is not None], dim=1)
    rows, grad = _loss_and_grad(
        [p.detach().numpy() for p in leaves], X.numpy(), y.numpy(), w.numpy()
    )
    torch.testing.assert_close(torch.from_numpy(rows), ensemble._row_losses(leaves, X, y).detach())
    torch.testing.assert_close(torch.from_numpy(grad), expected)


def test_the_samplers_hand_written_gradient_is_autograds() -> None:
    """Samplers train on a gradient written by hand (numpy); it must be autograd's of the
    mean Gaussian NLL with a clamped log-variance, clamped outputs included."""
    torch.manual_seed(0)
    params = _stack([_network(3, (8, 5), 2) for _ in range(3)])
    params[-1][..., 2:] += torch.tensor([20.0, 0.0])  # one log-variance held by the clamp
    gen = torch.Generator().manual_seed(1)
    X, Y = torch.rand(30, 3, generator=gen), torch.randn(30, 2, generator=gen)
    leaves = [p.clone().requires_grad_() for p in params]
    h = X.expand(3, 30, 3)
    for layer in range(0, len(leaves) - 2, 2):
        h = torch.relu(torch.baddbmm(leaves[layer + 1], h, leaves[layer]))
    mean, log_var = torch.baddbmm(leaves[-1], h, leaves[-2]).chunk(2, dim=2)
    log_var = log_var.clamp(-12.0, 4.0)
    expected = (0.5 * (log_var + (Y - mean) ** 2 * torch.exp(-log_var))).mean(dim=(1, 2))
    expected.sum().backward()
    loss, grads = _nll_and_grad([p.numpy() for p in params], X.numpy(), Y.numpy())
    torch.testing.assert_close(torch.from_numpy(loss), expected.detach())
    assert leaves[-1].grad is not None and float(leaves[-1].grad[0, 0, 2].abs()) == 0.0
    for grad, leaf in zip(grads, leaves, strict=True):
        torch.testing.assert_close(torch.from_numpy(grad), leaf.grad)


def test_dropping_the_rows_out_of_a_members_bag_changes_no_loss_or_gradient() -> None:
    """Training computes each member's bootstrap bag only (``_held_rows``); each member's
    loss and gradient must be those over every distinct row, where the rest weigh 0."""
    rng = np.random.default_rng(0)
    X = rng.uniform(size=(300, 4))
    y = (X[:, 0] > X[:, 1]).astype(np.int64)
    ensemble = MLPEnsemble(n_members=4)
    ensemble.n_features_in_ = X.shape[1]
    ensemble.low_, ensemble.scale_ = X.min(axis=0), np.ptp(X, axis=0)
    every = ensemble._distinct(X, y).members([5, 6, 7, 8])
    held = _held_rows(*every)
    assert held[0].shape[1] < 0.75 * every[0].shape[1]  # about a third was out of the bags
    assert torch.equal((held[2] > 0).sum(dim=1), (every[2] > 0).sum(dim=1))
    params = [p.double().numpy() for p in ensemble._init([1, 2, 3, 4])]

    def rows_and_grad(X: torch.Tensor, y: torch.Tensor, w: torch.Tensor) -> tuple[np.ndarray, ...]:
        return _loss_and_grad(params, X.double().numpy(), y.double().numpy(), w.numpy())

    full_rows, full_grad = rows_and_grad(*every)
    rows, grad = rows_and_grad(*held)
    np.testing.assert_allclose(grad, full_grad, rtol=1e-10, atol=1e-12)
    loss = (rows * held[2].numpy()).sum(axis=1)
    np.testing.assert_allclose(loss, (full_rows * every[2].numpy()).sum(axis=1), rtol=1e-12, atol=0)
    no_bag = ensemble._distinct(X, y).members([5, 6])[:2]
    assert _held_rows(*no_bag, torch.full((2, 300), 1 / 300))[0] is no_bag[0]  # nothing left out


def test_lbfgs_ensemble_fits_every_row_and_agrees_with_the_expert(domain: PickPlace1D) -> None:
    """The default solver meets the ensemble's per-row tolerance for every member trained
    on every row (Adam at its 4,000-step cap mostly does not), and the default ensemble
    (bootstrap members) agrees with the expert on held-out atoms, measured where errors
    are: balanced accuracy, the true atoms being rare."""
    X, y = _covers_atoms(domain, 40, "demo")
    Xt, yt = _covers_atoms(domain, 50, "test")
    every_row = MLPEnsemble(random_state=SEED, bootstrap=False).fit(X, y)
    assert every_row.solver == "lbfgs"
    assert len(every_row.train_loss_) == every_row.n_members  # no member dropped
    p = every_row.member_proba(X)  # every member trains on every row
    loss = -np.log(np.where(y > 0, p, 1.0 - p))
    assert (loss.max(axis=1) < every_row.tol).all()
    assert every_row.n_iter_ < every_row._max_iter()
    clf = MLPEnsemble(random_state=SEED).fit(X, y)  # the default: bootstrap members
    predicted = clf.predict_proba(Xt)[:, 1] > 0.5
    positive = yt.astype(bool)
    balanced = 0.5 * (predicted[positive].mean() + (~predicted[~positive]).mean())
    assert positive.sum() >= 30 and balanced > 0.95


def test_a_warm_start_first_computes_the_previous_sampler_exactly(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """Continuing a sampler on data with new ranges re-expresses its network for the new
    normalisation: with zero learning it gives the distribution it gave before."""
    part = max(
        learn_operators(demos, domain.predicates, domain.expert_interpretation()),
        key=lambda p: len(p.segments),
    )
    X = np.stack([s.transition.state.vec(s.objects) for s in part.segments])
    Y = np.array([s.transition.action.params for s in part.segments])
    half = len(X) // 2
    first = fit_sampler(X[:half], Y[:half], part.operator.controller, SEED, n_iter=200)
    same = continue_sampler(first, X, Y, n_iter=1, learning_rate=0.0)
    assert not torch.equal(same.stats["x_scale"], first.stats["x_scale"]) or not torch.equal(
        same.stats["x_shift"], first.stats["x_shift"]
    )
    for seg in part.segments:
        before = first.distribution(seg.transition.state, seg.objects)
        after = same.distribution(seg.transition.state, seg.objects)
        np.testing.assert_allclose(after, before, rtol=1e-4, atol=1e-5)
    moved = continue_sampler(first, X, Y, n_iter=200)
    assert moved.train_nll < same.train_nll  # and then it learns from the new rows


def test_samplers_continue_by_signature_and_survive_a_json_round_trip(
    domain: PickPlace1D, demos: list[Transition]
) -> None:
    """New data for an operator continues its last fit (found by signature, not by name);
    the memory written to a checkpoint and read back gives the same samplers."""
    expert = domain.expert_interpretation()
    memory = SamplerMemory()
    early = learn_operators(demos[:60], domain.predicates, expert, 5)
    learn_samplers(early, SEED, 100, memory, restarts=2, warm_iter=20)
    assert memory.fresh == sum(op.controller.param_dim > 0 for op in (p.operator for p in early))
    memory.rotate()
    later = learn_operators(demos, domain.predicates, expert, 5)
    assert {signature(p.operator) for p in early} <= {signature(p.operator) for p in later}
    fresh_before = memory.fresh
    operators = learn_samplers(later, SEED, 100, memory, restarts=2, warm_iter=20)
    assert memory.warm >= 1 and memory.warm + (memory.fresh - fresh_before) == len(later)
    memory.rotate()
    controllers = {c.name: c for c in domain.controllers}
    restored = SamplerMemory.from_json(json.loads(json.dumps(memory.to_json())), controllers)
    again = learn_samplers(later, SEED, 100, restored, restarts=2, warm_iter=20)
    assert restored.hits == len(later) and restored.warm == restored.fresh == 0
    for part, a, b in zip(later, operators, again, strict=True):
        assert isinstance(a.sampler, GaussianSampler) and isinstance(b.sampler, GaussianSampler)
        seg = part.segments[-1]
        np.testing.assert_array_equal(
            a.sampler.distribution(seg.transition.state, seg.objects),
            b.sampler.distribution(seg.transition.state, seg.objects),
        )


def test_lbfgs_stops_at_a_kink_instead_of_running_to_its_cap() -> None:
    """A minimum where the gradient jumps (as at a ReLU kink) is approached, and then the
    problem stops: no step along the gradient lowers the loss, and steps too short to
    change x are not taken as progress (they once ran hard ensemble fits to the cap)."""
    targets = np.array([[0.3, -1.0], [2.0, 0.5], [-0.7, 0.1]])
    calls = []

    def objective(x: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        calls.append(len(idx))
        r = x - targets[idx]
        loss = np.abs(r).sum(axis=1) + 0.5 * r[:, 1] ** 2
        grad = np.sign(r) + np.stack([np.zeros(len(idx)), r[:, 1]], axis=1)
        return loss, grad, np.zeros(len(idx), dtype=bool)

    result = minimize(objective, np.zeros((3, 2)), max_iter=1000)
    np.testing.assert_allclose(result.x, targets, atol=1e-9)
    assert (result.iterations < 100).all()
    assert len(calls) < 400


def test_a_large_fit_is_shared_by_two_processes_with_the_same_result(
    domain: PickPlace1D,
) -> None:
    """Past ``split_rows`` the members train in two batches; forking one batch to a child
    process (``n_jobs=2``) gives exactly the weights of training both here (``n_jobs=1``),
    so a run's results never depend on how many cores it had."""
    X, y = _covers_atoms(domain, 40, "demo")
    ensemble = MLPEnsemble(random_state=SEED, split_rows=50)
    assert len(ensemble._batches(10, 51)) == 2 and len(ensemble._batches(10, 50)) == 1
    here = MLPEnsemble(random_state=SEED, split_rows=50, n_jobs=1).fit(X, y)
    shared = MLPEnsemble(random_state=SEED, split_rows=50, n_jobs=2).fit(X, y)
    for a, b in zip(here.weights_, shared.weights_, strict=True):
        assert np.array_equal(a, b)
    assert here.n_iter_ == shared.n_iter_
