"""Sampler learning: a Gaussian over controller parameters per operator (paper §3.2).

Each learned operator's sampler is an MLP (two hidden layers of 32, ReLU) from the
concatenated features of the operator's arguments, in parameter order, to the mean and
log-variance of a diagonal Gaussian over the controller's continuous parameters. It is
fitted by Gaussian negative log-likelihood on the partition's transitions, full batch,
with Adam (the paper: as Chitnis et al. 2021, without their discriminator and rejection
sampling) for ``SAMPLER_ITERATIONS`` = 1,000 iterations, as the authors' code does, from
``SAMPLER_RESTARTS`` = 8 initialisations at once, keeping the best (see :func:`fit_sampler`).

Both settings were measured on PickPlace1D ``main``
(docs/notes/2026-12-15-results-s03-active-loop.md). Restarts: with one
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

import copy
import itertools
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from apl.config import SAMPLER_ITERATIONS, SAMPLER_RESTARTS
from apl.learning import mlp
from apl.learning.cache import digest
from apl.learning.dataset import derived_seed
from apl.learning.features import column_scaling
from apl.learning.operator_learning import Partition
from apl.learning.threads import single_thread
from apl.operators import Operator
from apl.structs import Array, Controller, LiftedAtom, Object, State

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
    """:func:`~apl.learning.features.column_scaling` as float32 tensors.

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
        self,
        net: torch.nn.Sequential,
        stats: dict[str, torch.Tensor],
        controller: Controller,
        train_nll: float = float("nan"),
    ) -> None:
        self.net = net
        self.stats = stats
        self.controller = controller
        #: mean Gaussian NLL on the training data at the end of the fit (standardised units)
        self.train_nll = train_nll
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
    ``seed`` itself), are trained together, their weights stacked into (k, ...) arrays
    with one batched matmul per layer (as the ensemble's members are); the one with
    the lowest final training NLL is kept (the module's docstring has the measurements
    behind this). Each network's loss is its own mean NLL, so
    its gradient, and Adam's update, are those it would get if trained alone; the
    restarts cost little more than one network, since a step of these small networks is
    mostly per-call overhead.
    """
    if restarts < 1 or n_iter < 1:
        raise ValueError("restarts and n_iter must be at least 1")
    stats = _stats(X, Y)
    seeds = [seed, *np.random.SeedSequence(seed).generate_state(restarts - 1).tolist()]
    nets = []
    with torch.random.fork_rng(devices=[]):  # seeded initialisation, global RNG untouched
        for s in seeds:
            torch.manual_seed(s)
            nets.append(_network(X.shape[1], hidden, Y.shape[1]))
    return _train(_stack(nets), nets, stats, X, Y, controller, n_iter, learning_rate)


#: Adam's learning rate in a warm-started sampler fit (see :func:`continue_sampler`)
WARM_LEARNING_RATE = 1e-4


def continue_sampler(
    previous: GaussianSampler,
    X: np.ndarray,
    Y: np.ndarray,
    n_iter: int,
    learning_rate: float = WARM_LEARNING_RATE,
) -> GaussianSampler:
    """``previous`` trained ``n_iter`` more Adam steps on new data X, Y (a warm start).

    The learning rate is a tenth of a fresh fit's: Adam's first steps move every weight by
    about the learning rate whatever its gradient, which from a fitted network is a jump
    away from the optimum (on PickPlace1D's demonstrations, 250 steps at 1e-3 ended 0.17
    nats above a fresh fit, at 1e-4 within 0.06, or below it).

    The new data's ranges renormalise inputs and targets, so the network is first
    rewritten to compute exactly the distribution it did: the first layer absorbs the
    inputs' new shift and scale, the mean's outputs and the log-variance's biases the
    targets' (up to the log-variance's clamp). Adam starts with fresh moments.
    """
    stats = _stats(X, Y)
    old = previous.stats
    r = stats["x_scale"] / old["x_scale"]
    c = (stats["x_shift"] - old["x_shift"]) / old["x_scale"]
    q = old["y_scale"] / stats["y_scale"]
    m = (old["y_shift"] - stats["y_shift"]) / stats["y_scale"]
    params = [p.detach().clone() for p in _stack([previous.net])]
    first_w, first_b = params[0], params[1]
    params[1] = first_b + (c @ first_w[0])[None, None, :]
    params[0] = r[None, :, None] * first_w
    p = q.shape[0]
    last_w, last_b = params[-2], params[-1]
    scale_out = torch.cat([q, torch.ones_like(q)])
    shift_out = torch.cat([m, 2.0 * torch.log(q)])
    last_b = last_b.clone()
    last_b[..., :p] *= q
    params[-2] = last_w * scale_out
    params[-1] = last_b + shift_out
    net = copy.deepcopy(previous.net)
    return _train(params, [net], stats, X, Y, previous.controller, n_iter, learning_rate)


def _stats(X: np.ndarray, Y: np.ndarray) -> dict[str, torch.Tensor]:
    x_shift, x_scale = _spread(X)
    y_shift, y_scale = _spread(Y)
    return {"x_shift": x_shift, "x_scale": x_scale, "y_shift": y_shift, "y_scale": y_scale}


def _train(
    params: list[torch.Tensor],
    nets: Sequence[torch.nn.Sequential],
    stats: dict[str, torch.Tensor],
    X: np.ndarray,
    Y: np.ndarray,
    controller: Controller,
    n_iter: int,
    learning_rate: float,
) -> GaussianSampler:
    """Adam on the stacked networks ``params`` (one per net); the best one as a sampler.

    Written in numpy, float32, with the gradient by hand (:func:`_nll_and_grad`) and one
    Adam update over a flat buffer holding every weight: a step of these small networks
    was mostly autograd's bookkeeping and ``torch.optim.Adam``'s per-tensor loop, and a
    warm start (250 steps of one network) takes about a third of torch's time this way
    (docs/notes/2026-12-21-performance-s19-numpy-fits.md). The update is ``torch.optim.Adam``'s.
    """
    shift, scale = stats["x_shift"].numpy(), stats["x_scale"].numpy()
    Xn = (np.asarray(X, dtype=np.float32) - shift) / scale
    y_shift, y_scale = stats["y_shift"].numpy(), stats["y_scale"].numpy()
    Yn = (np.asarray(Y, dtype=np.float32) - y_shift) / y_scale
    flat = np.concatenate([p.detach().numpy().ravel() for p in params]).astype(np.float32)
    grad = np.empty_like(flat)
    weights, grads = _views(flat, params), _views(grad, params)
    first, second = np.zeros_like(flat), np.zeros_like(flat)
    with single_thread():
        for step in range(1, n_iter + 1):
            for into, g in zip(grads, _nll_and_grad(weights, Xn, Yn)[1], strict=True):
                into[...] = g
            first *= _BETA1
            first += (1.0 - _BETA1) * grad
            second *= _BETA2
            second += (1.0 - _BETA2) * grad * grad
            denom = np.sqrt(second) / math.sqrt(1.0 - _BETA2**step) + _ADAM_EPS
            flat -= (learning_rate / (1.0 - _BETA1**step)) * first / denom
        final = np.nan_to_num(_nll_and_grad(weights, Xn, Yn)[0].astype(np.float64), nan=np.inf)
    best = int(np.argmin(final))
    log.debug("sampler for %s: training NLL per restart %s", controller.name, final.round(3))
    net = nets[best]
    with torch.no_grad():
        for linear, weight, bias in zip(_linears(net), weights[::2], weights[1::2], strict=True):
            linear.weight.copy_(torch.from_numpy(weight[best].T.copy()))
            linear.bias.copy_(torch.from_numpy(bias[best, 0].copy()))
    return GaussianSampler(net.eval(), stats, controller, float(final[best]))


#: ``torch.optim.Adam``'s defaults, which the samplers have always used
_BETA1, _BETA2, _ADAM_EPS = 0.9, 0.999, 1e-8


def _views(flat: np.ndarray, like: Sequence[torch.Tensor]) -> list[np.ndarray]:
    """``flat`` cut into consecutive views shaped like the tensors ``like``."""
    ends = np.cumsum([t.numel() for t in like])
    return [part.reshape(t.shape) for part, t in zip(np.split(flat, ends[:-1]), like, strict=True)]


def _stack(nets: Sequence[torch.nn.Sequential]) -> list[torch.Tensor]:
    """The networks' weights (k, in, out) and biases (k, 1, out), layer by layer."""
    layers = [_linears(net) for net in nets]
    params = []
    for same_layer in zip(*layers, strict=True):
        params.append(torch.stack([m.weight.detach().T for m in same_layer]))
        params.append(torch.stack([m.bias.detach()[None] for m in same_layer]))
    return params


def _linears(net: torch.nn.Sequential) -> list[torch.nn.Linear]:
    return [m for m in net if isinstance(m, torch.nn.Linear)]


def _nll_and_grad(
    params: Sequence[np.ndarray], X: np.ndarray, Y: np.ndarray
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Each stacked network's mean Gaussian NLL (k,) on rows X (n, d), targets Y (n, p),
    and its gradient with respect to each of ``params`` (weights (k, in, out) and biases
    (k, 1, out), layer by layer). The log-variance is clamped, and passes no gradient
    where the clamp holds it (as ``torch.clamp``). Checked against autograd in
    tests/test_fitting.py."""
    hidden, out = mlp.forward(params, X)
    p = Y.shape[1]
    mean, raw = out[..., :p], out[..., p:]
    log_var = np.clip(raw, _LOG_VAR_MIN, _LOG_VAR_MAX)
    diff = Y - mean
    precision = np.exp(-log_var)
    squared = diff * diff * precision
    scale = np.float32(1.0 / (X.shape[0] * p))
    loss = 0.5 * (log_var + squared).sum(axis=(1, 2)) * scale
    delta = np.empty_like(out)
    delta[..., :p] = -diff * precision * scale
    inside = (raw >= _LOG_VAR_MIN) & (raw <= _LOG_VAR_MAX)
    delta[..., p:] = 0.5 * (1.0 - squared) * scale * inside
    return loss, mlp.backward(params, hidden, delta)


def signature(op: Operator) -> str:
    """What identifies an operator across retrainings: its controller, parameters,
    preconditions and effects. Not its name: names follow the order in which operators
    first appear in the data, so one operator's name can move to another's."""

    def atoms(group: frozenset[LiftedAtom]) -> str:
        return ",".join(sorted(f"{a.predicate.name}({' '.join(v.name for v in a.variables)})"
                               for a in group))  # fmt: skip

    params = " ".join(f"{v.name}:{v.type.name}" for v in op.parameters)
    args = " ".join(v.name for v in op.controller_args)
    return (
        f"{op.controller.name}({args})|{params}|pre:{atoms(op.preconditions)}"
        f"|add:{atoms(op.add_effects)}|del:{atoms(op.delete_effects)}"
    )


@dataclass(frozen=True)
class SamplerFit:
    """A fitted sampler, the digest of what it was fitted to, and how it was made."""

    key: str
    sampler: GaussianSampler
    #: the NLL of the last fit from scratch in this line of warm starts: a warm fit whose
    #: NLL exceeds it by more than ``WARM_MARGIN`` is replaced by a fit from scratch
    fresh_nll: float


#: nats by which a warm fit's training NLL may exceed the last fresh fit's before the
#: warm fit is thrown away and the sampler fitted from scratch
WARM_MARGIN = 0.1


class SamplerMemory:
    """The last retraining's sampler per operator signature: reused when its data did not
    change, continued (warm-started) when it did, dropped when the operator is gone.

    Unlike a classifier, a warm-started sampler depends on the history of fits, not on the
    data alone; so the memory is saved in the run's checkpoint (:meth:`to_json`), and a
    resumed run, or ``apl plan --run``, continues from exactly the samplers the run had.
    """

    def __init__(self) -> None:
        self._kept: dict[str, SamplerFit] = {}
        self._used: dict[str, SamplerFit] = {}
        self.hits = 0  # data unchanged: the same sampler
        self.warm = 0  # continued from the previous fit
        self.fresh = 0  # fitted from scratch

    def get(self, sig: str) -> SamplerFit | None:
        return self._used.get(sig) or self._kept.get(sig)

    def put(self, sig: str, fit: SamplerFit) -> None:
        self._used[sig] = fit

    def rotate(self) -> None:
        """Keep only the fits used since the last rotation."""
        self._kept, self._used = self._used, {}

    def to_json(self) -> dict[str, Any]:
        """The kept fits as plain JSON: weights as lists of numbers (exact for float32)."""
        return {
            sig: {
                "key": fit.key,
                "fresh_nll": fit.fresh_nll,
                "train_nll": fit.sampler.train_nll,
                "controller": fit.sampler.controller.name,
                "tensors": {
                    name: {"shape": list(t.shape), "values": t.reshape(-1).tolist()}
                    for name, t in fit.sampler.state_dict().items()
                },
            }
            for sig, fit in sorted(self._kept.items())
        }

    @classmethod
    def from_json(
        cls, data: dict[str, Any], controllers: Mapping[str, Controller]
    ) -> SamplerMemory:
        """Rebuild a memory from :meth:`to_json`'s output; raises ValueError, KeyError or
        TypeError on data that is not such output."""
        memory = cls()
        for sig, entry in data.items():
            tensors = {
                name: torch.tensor(t["values"], dtype=torch.float32).reshape(t["shape"])
                for name, t in entry["tensors"].items()
            }
            sampler = GaussianSampler.from_state_dict(tensors, controllers[entry["controller"]])
            sampler.train_nll = float(entry["train_nll"])
            memory._kept[str(sig)] = SamplerFit(
                str(entry["key"]), sampler, float(entry["fresh_nll"])
            )
        return memory


def learn_samplers(
    partitions: Sequence[Partition],
    seed: int,
    n_iter: int = SAMPLER_ITERATIONS,
    memory: SamplerMemory | None = None,
    restarts: int = SAMPLER_RESTARTS,
    warm_iter: int = 0,
) -> list[Operator]:
    """Each partition's operator with a sampler fitted to its transitions.

    A controller without continuous parameters needs no sampler (None). Each operator's
    seed comes from ``seed`` and its signature, so adding an operator changes no other
    sampler. With ``memory``, an operator whose signature, data and settings are those of
    the remembered fit gets that sampler back (fitting is deterministic, so it is the
    sampler a refit gives); and with ``warm_iter`` > 0, one whose data changed continues
    from the remembered fit for ``warm_iter`` Adam steps instead of ``restarts`` fits of
    ``n_iter`` steps from scratch, unless its NLL then exceeds the last fresh fit's by more
    than ``WARM_MARGIN`` (docs/performance.md has the measurements).
    """
    operators = []
    for part in partitions:
        op = part.operator
        if op.controller.param_dim == 0:
            operators.append(op.with_sampler(None))
            continue
        X = np.stack([s.transition.state.vec(s.objects) for s in part.segments])
        Y = np.array([s.transition.action.params for s in part.segments], dtype=np.float64)
        sig = signature(op)
        op_seed = derived_seed(seed, sig)
        key = digest(sig, op_seed, n_iter, restarts, warm_iter, X, Y)
        last = memory.get(sig) if memory is not None else None
        if last is not None and last.key == key:
            fit = last
            if memory is not None:
                memory.hits += 1
        else:
            fit = _fit(X, Y, op.controller, op_seed, n_iter, restarts, warm_iter, last, memory)
            fit = SamplerFit(key, fit.sampler, fit.fresh_nll)
        if memory is not None:
            memory.put(sig, fit)
        sampler = fit.sampler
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


def _fit(
    X: np.ndarray,
    Y: np.ndarray,
    controller: Controller,
    seed: int,
    n_iter: int,
    restarts: int,
    warm_iter: int,
    last: SamplerFit | None,
    memory: SamplerMemory | None,
) -> SamplerFit:
    """A warm fit from ``last`` where allowed and good enough, else a fit from scratch."""
    if last is not None and warm_iter > 0 and _finite(last.sampler):
        warm = continue_sampler(last.sampler, X, Y, warm_iter)
        if math.isfinite(warm.train_nll) and warm.train_nll <= last.fresh_nll + WARM_MARGIN:
            if memory is not None:
                memory.warm += 1
            return SamplerFit("", warm, last.fresh_nll)
        log.debug(
            "sampler for %s: warm fit NLL %.3f exceeds the last fresh fit's %.3f by more than "
            "%.2f; fitting from scratch", controller.name, warm.train_nll, last.fresh_nll,
            WARM_MARGIN,
        )  # fmt: skip
    if memory is not None:
        memory.fresh += 1
    sampler = fit_sampler(X, Y, controller, seed, n_iter, restarts)
    return SamplerFit("", sampler, sampler.train_nll)


def _finite(sampler: GaussianSampler) -> bool:
    """Whether every weight and normalisation of ``sampler`` is a finite number."""
    return all(bool(torch.isfinite(v).all()) for v in sampler.state_dict().values())
