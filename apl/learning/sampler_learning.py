"""Sampler learning: a Gaussian over controller parameters per operator (paper §3.2).

Each learned operator's sampler is an MLP (two hidden layers of 32, ReLU) from the
concatenated features of the operator's arguments, in parameter order, to the mean and
log-variance of a diagonal Gaussian over the controller's continuous parameters. It is
fitted by Gaussian negative log-likelihood on the partition's transitions, full batch,
with Adam (the paper: as Chitnis et al. 2021, without their discriminator and rejection
sampling) for ``SAMPLER_ITERATIONS`` = 3,000 iterations. The authors' code stops at
1,000, where some initialisations had not yet found the mean: on one PickPlace1D run,
after 192 transitions, the place sampler fitted with the run's seed covered the target in
5% of draws (tasks solved fell from 44 to 12 of 50 between two episodes), and over 12
seeds its worst fit covered it in 5% at 1,000 iterations, 15% at 2,000 and 62% at 3,000.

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

from apl.config import SAMPLER_ITERATIONS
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
            for m in net
            if isinstance(m, torch.nn.Linear)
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
    hidden: Sequence[int] = (32, 32),
    learning_rate: float = 1e-3,
) -> GaussianSampler:
    """Fit a Gaussian sampler to inputs X (n, d) and controller parameters Y (n, p)."""
    x_shift, x_scale = _spread(X)
    y_shift, y_scale = _spread(Y)
    Xt = (torch.as_tensor(X, dtype=torch.float32) - x_shift) / x_scale
    Yt = (torch.as_tensor(Y, dtype=torch.float32) - y_shift) / y_scale
    with torch.random.fork_rng(devices=[]):  # seeded initialisation, global RNG untouched
        torch.manual_seed(seed)
        net = _network(X.shape[1], hidden, Y.shape[1])
    opt = torch.optim.Adam(net.parameters(), lr=learning_rate)
    with single_thread():
        for _ in range(n_iter):
            opt.zero_grad(set_to_none=True)
            mean, log_var = net(Xt).chunk(2, dim=1)
            log_var = log_var.clamp(_LOG_VAR_MIN, _LOG_VAR_MAX)
            nll = 0.5 * (log_var + (Yt - mean) ** 2 * torch.exp(-log_var))
            nll.mean().backward()
            opt.step()
    stats = {"x_shift": x_shift, "x_scale": x_scale, "y_shift": y_shift, "y_scale": y_scale}
    return GaussianSampler(net.eval(), stats, controller)


def learn_samplers(
    partitions: Sequence[Partition],
    seed: int,
    n_iter: int = SAMPLER_ITERATIONS,
    cache: FitCache[GaussianSampler] | None = None,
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
            return fit_sampler(X, Y, c, s, n_iter)

        if cache is None:
            sampler = fit()
        else:
            sampler = cache.get(digest(op.controller.name, op_seed, n_iter, X, Y), fit)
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
