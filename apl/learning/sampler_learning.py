"""Sampler learning: a Gaussian over controller parameters per operator (paper §3.2).

Each learned operator's sampler is an MLP (two hidden layers of 32, ReLU) from the
concatenated features of the operator's arguments, in parameter order, to the mean and
log-variance of a diagonal Gaussian over the controller's continuous parameters. It is
fitted by Gaussian negative log-likelihood on the partition's transitions, full batch,
with Adam (the paper: as Chitnis et al. 2021, without their discriminator and rejection
sampling) for ``SAMPLER_ITERATIONS`` = 1,000 iterations, as the authors' code does, from
``SAMPLER_RESTARTS`` = 8 initialisations at once, keeping the best (see :func:`fit_sampler`).

Both settings were measured on PickPlace1D ``main`` (docs/results.md). Restarts: with one
initialisation some fits fail; one place sampler, after 282 transitions, sent 1 of 190
draws into a place region and tasks solved fell from 50 to 5 for an episode. On the
place-and-cover partition of a 132-transition run (85 transitions, expert
interpretation, 12 seeds; the share of drawn actions whose operator's effects then hold),
3,000 iterations of one network gave worst seed 24%, mean 75%, and 1,000 iterations, best
of 8, worst 75%, mean 80%. Iterations: 3,000 (best of 8) fits tighter samplers, with
fewer execution failures on the same classifiers (one run's final models: 50/50 against
45/50 at 1,000), but in three 300-transition runs one seed stalled at 19-20/50 for more
than 100 transitions, asking little, which no seed did at 1,000 (a guess at why, not
shown: tighter samplers give the lookahead explorer less varied placements to find
uncertain states among). 1,000 is also a third of the cost.

Inputs and targets are shifted and scaled per column (see :func:`_spread`); samples are
mapped back and clipped to the controller's bounds. Everything a sampler needs is in its
``state_dict`` (tensors only), so it is saved with ``torch.save`` and loaded with
``torch.load(weights_only=True)``.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Sequence

import numpy as np
import torch

from apl.config import SAMPLER_ITERATIONS, SAMPLER_RESTARTS
from apl.learning.cache import FitCache, digest
from apl.learning.dataset import column_scaling, derived_seed
from apl.learning.operator_learning import Partition
from apl.learning.threads import single_thread
from apl.operators import Operator
from apl.structs import Array, Controller, Object, State

log = logging.getLogger(__name__)

#: log-variance limits (standardised units): keeps the NLL finite when a partition's
#: parameters are (nearly) constant, and the samples from spreading past the data
_LOG_VAR_MIN, _LOG_VAR_MAX = -12.0, 4.0


def _network(n_in: int, hidden: Sequence[int], n_out: int) -> torch.nn.Sequential:
    sizes = [n_in, *hidden]
    layers: list[torch.nn.Module] = []
    for fan_in, fan_out in itertools.pairwise(sizes):
        layers += [torch.nn.Linear(fan_in, fan_out), torch.nn.ReLU()]
    layers.append(torch.nn.Linear(sizes[-1], 2 * n_out))
    return torch.nn.Sequential(*layers)


def _spread(values: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`~apl.learning.dataset.column_scaling` as float32 tensors.

    Standardising instead stretches small-range columns, and with them their noise: on
    PickPlace1D, where the hand must land within 0.003 of a target's centre, samples
    from standardised fits covered the target in 56% of draws against 83% here (3,000
    iterations, expert-labelled demonstrations).
    """
    low, scale = column_scaling(values)
    return torch.as_tensor(low, dtype=torch.float32), torch.as_tensor(scale, dtype=torch.float32)


class GaussianSampler:
    """A learned sampler: the :class:`~apl.operators.Sampler` protocol over a Gaussian MLP."""

    def __init__(
        self, net: torch.nn.Sequential, stats: dict[str, torch.Tensor], controller: Controller
    ) -> None:
        self.net = net
        self.stats = stats
        self.controller = controller
        # numpy copies for inference: refinement asks for one sample at a time, and for a
        # single row numpy's matmuls cost a fraction of torch's per-call overhead
        self._layers = [
            (m.weight.detach().double().numpy().T, m.bias.detach().double().numpy())
            for m in _linears(net)
        ]
        self._np_stats = {k: v.double().numpy() for k, v in stats.items()}

    def distribution(self, state: State, objects: Sequence[Object]) -> tuple[Array, Array]:
        """Mean and standard deviation of the Gaussian, in the controller's units."""
        st = self._np_stats
        h = (state.vec(objects) - st["x_shift"]) / st["x_scale"]
        for weight, bias in self._layers[:-1]:
            h = np.maximum(h @ weight + bias, 0.0)
        weight, bias = self._layers[-1]
        out = h @ weight + bias
        mean, log_var = out[: out.shape[0] // 2], out[out.shape[0] // 2 :]
        std = np.exp(0.5 * np.clip(log_var, _LOG_VAR_MIN, _LOG_VAR_MAX))
        return mean * st["y_scale"] + st["y_shift"], std * st["y_scale"]

    def __call__(self, state: State, objects: Sequence[Object], rng: np.random.Generator) -> Array:
        mean, std = self.distribution(state, objects)
        sample = mean + std * rng.standard_normal(mean.shape[0])
        return np.clip(sample, self.controller.low, self.controller.high)

    def state_dict(self) -> dict[str, torch.Tensor]:
        """The network's weights and the normalisation, as plain tensors."""
        state = {f"net.{k}": v.detach().clone() for k, v in self.net.state_dict().items()}
        state.update({k: v.clone() for k, v in self.stats.items()})
        return state

    @classmethod
    def from_state_dict(
        cls, state: dict[str, torch.Tensor], controller: Controller
    ) -> GaussianSampler:
        """Rebuild a sampler from :meth:`state_dict`; the layer sizes come from the weights."""
        weights = sorted(
            (k for k in state if k.startswith("net.") and k.endswith(".weight")),
            key=lambda k: int(k.split(".")[1]),
        )
        sizes = [state[k].shape[1] for k in weights] + [state[weights[-1]].shape[0] // 2]
        if sizes[-1] != controller.param_dim:
            raise ValueError(
                f"sampler weights are for {sizes[-1]} parameter(s); controller "
                f"{controller.name} takes {controller.param_dim}"
            )
        net = _network(sizes[0], sizes[1:-1], sizes[-1])
        net.load_state_dict({k[len("net.") :]: v for k, v in state.items() if k.startswith("net.")})
        stats = {k: state[k] for k in ("x_shift", "x_scale", "y_shift", "y_scale")}
        return cls(net, stats, controller)


def fit_sampler(
    X: np.ndarray,
    Y: np.ndarray,
    controller: Controller,
    seed: int,
    n_iter: int = SAMPLER_ITERATIONS,
    restarts: int = SAMPLER_RESTARTS,
    hidden: Sequence[int] = (32, 32),
    learning_rate: float = 1e-3,
) -> GaussianSampler:
    """Fit a Gaussian sampler to inputs X (n, d) and controller parameters Y (n, p).

    ``restarts`` networks, initialised with seeds drawn from ``seed`` (the first with
    ``seed`` itself), are trained together, their weights stacked into (k, ...) tensors
    with one ``torch.baddbmm`` per layer (as the ensemble's members are); the one with
    the lowest final training NLL is kept (the module's docstring has the measurements
    behind this). Each network's loss is its own mean NLL, so
    its gradient, and Adam's update, are those it would get if trained alone; the
    restarts cost little more than one network, since a step of these small networks is
    mostly per-call overhead.
    """
    if restarts < 1 or n_iter < 1:
        raise ValueError("restarts and n_iter must be at least 1")
    x_shift, x_scale = _spread(X)
    y_shift, y_scale = _spread(Y)
    Xt = (torch.as_tensor(X, dtype=torch.float32) - x_shift) / x_scale
    Yt = (torch.as_tensor(Y, dtype=torch.float32) - y_shift) / y_scale
    seeds = [seed, *np.random.SeedSequence(seed).generate_state(restarts - 1).tolist()]
    nets = []
    with torch.random.fork_rng(devices=[]):  # seeded initialisation, global RNG untouched
        for s in seeds:
            torch.manual_seed(s)
            nets.append(_network(X.shape[1], hidden, Y.shape[1]))
    params = _stack(nets)
    opt = torch.optim.Adam(params, lr=learning_rate, fused=True)
    Xs, Ys = Xt.expand(restarts, *Xt.shape), Yt.expand(restarts, *Yt.shape)
    with single_thread():
        for _ in range(n_iter):
            opt.zero_grad(set_to_none=True)
            _nll(params, Xs, Ys).sum().backward()
            opt.step()
        with torch.no_grad():
            final = np.nan_to_num(_nll(params, Xs, Ys).double().numpy(), nan=np.inf)
    best = int(np.argmin(final))
    log.debug("sampler for %s: training NLL per restart %s", controller.name, final.round(3))
    net = nets[best]
    with torch.no_grad():
        for linear, weight, bias in zip(_linears(net), params[::2], params[1::2], strict=True):
            linear.weight.copy_(weight[best].T)
            linear.bias.copy_(bias[best, 0])
    stats = {"x_shift": x_shift, "x_scale": x_scale, "y_shift": y_shift, "y_scale": y_scale}
    return GaussianSampler(net.eval(), stats, controller)


def _stack(nets: Sequence[torch.nn.Sequential]) -> list[torch.Tensor]:
    """The networks' weights (k, in, out) and biases (k, 1, out), layer by layer."""
    layers = [_linears(net) for net in nets]
    params = []
    for same_layer in zip(*layers, strict=True):
        params.append(torch.stack([m.weight.detach().T for m in same_layer]).requires_grad_())
        params.append(torch.stack([m.bias.detach()[None] for m in same_layer]).requires_grad_())
    return params


def _linears(net: torch.nn.Sequential) -> list[torch.nn.Linear]:
    return [m for m in net if isinstance(m, torch.nn.Linear)]


def _nll(params: Sequence[torch.Tensor], X: torch.Tensor, Y: torch.Tensor) -> torch.Tensor:
    """Each stacked network's mean Gaussian NLL (k,) on rows X (k, n, d), targets Y (k, n, p)."""
    h = X
    for layer in range(0, len(params) - 2, 2):
        h = torch.relu(torch.baddbmm(params[layer + 1], h, params[layer]))
    mean, log_var = torch.baddbmm(params[-1], h, params[-2]).chunk(2, dim=2)
    log_var = log_var.clamp(_LOG_VAR_MIN, _LOG_VAR_MAX)
    return (0.5 * (log_var + (Y - mean) ** 2 * torch.exp(-log_var))).mean(dim=(1, 2))


def learn_samplers(
    partitions: Sequence[Partition],
    seed: int,
    n_iter: int = SAMPLER_ITERATIONS,
    cache: FitCache[GaussianSampler] | None = None,
    restarts: int = SAMPLER_RESTARTS,
) -> list[Operator]:
    """Each partition's operator with a sampler fitted to its transitions.

    A controller without continuous parameters needs no sampler (None). Each operator's
    seed comes from ``seed`` and its name, so adding an operator changes no other sampler.
    With ``cache``, a partition whose data, controller and seed are those of a cached fit
    gets that sampler back: fitting is deterministic, so it is the sampler a refit gives.
    """
    operators = []
    for part in partitions:
        op = part.operator
        if op.controller.param_dim == 0:
            operators.append(op.with_sampler(None))
            continue
        X = np.stack([s.transition.state.vec(s.objects) for s in part.segments])
        Y = np.array([s.transition.action.params for s in part.segments], dtype=np.float64)
        op_seed = derived_seed(seed, op.name)

        def fit(
            X: np.ndarray = X, Y: np.ndarray = Y, c: Controller = op.controller, s: int = op_seed
        ) -> GaussianSampler:
            return fit_sampler(X, Y, c, s, n_iter, restarts)

        if cache is None:
            sampler = fit()
        else:
            sampler = cache.get(digest(op.controller.name, op_seed, n_iter, restarts, X, Y), fit)
        if not _finite(sampler):  # NaN or inf in the data: the fit learned nothing usable
            log.warning(
                "operator %s: no sampler could be learned from its %d transitions (the fit "
                "is not finite); it samples uniformly within %s's bounds instead",
                op.name, len(part.segments), op.controller.name,
            )  # fmt: skip
            operators.append(op.with_sampler(None))
            continue
        operators.append(op.with_sampler(sampler))
    return operators


def _finite(sampler: GaussianSampler) -> bool:
    """Whether every weight and normalisation of ``sampler`` is a finite number."""
    return all(bool(torch.isfinite(v).all()) for v in sampler.state_dict().values())
