"""Stacked small MLPs trained together: k networks' weights as (k, ...) tensors, their
forward pass and gradient written out by hand, and Adam on their flattened parameters.

The classifier ensemble's members and a sampler's restarts are networks of two hidden
layers of 32 ReLU units, trained on a few hundred rows. At that size a training step is
mostly per-call overhead, so the code keeps the calls few: one ``baddbmm`` per layer for
all k networks, a backward pass written out (autograd's bookkeeping cost as much as the
arithmetic), and one Adam update over a single (k, n) tensor of every parameter instead of
one per weight matrix (docs/performance.md, session 16: a sampler's warm-start step took
about half the time of autograd and ``torch.optim.Adam``).

``params`` alternate stacked weights (k, in, out) and biases (k, 1, out); the hidden layers
are ReLU and the last layer is linear, its outputs (k, r, out) handed to the caller's loss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch

Params = list[torch.Tensor]


def forward(params: Params, X: torch.Tensor) -> tuple[list[torch.Tensor], torch.Tensor]:
    """The inputs of every layer (X, then each hidden layer's activations) and the last
    layer's outputs (k, r, out), for rows X (k, r, d)."""
    inputs = [X]
    for layer in range(0, len(params) - 2, 2):
        inputs.append(torch.relu(torch.baddbmm(params[layer + 1], inputs[-1], params[layer])))
    return inputs, torch.baddbmm(params[-1], inputs[-1], params[-2])


def backward(params: Params, inputs: Sequence[torch.Tensor], delta: torch.Tensor) -> torch.Tensor:
    """The gradient (k, n) with respect to the flattened parameters (in the order of
    :func:`flatten`), given :func:`forward`'s ``inputs`` and the gradient ``delta``
    (k, r, out) of the loss with respect to the outputs."""
    grads: list[torch.Tensor] = []
    for layer in range(len(params) - 2, -1, -2):
        below = inputs[layer // 2]
        grads.append(delta.sum(dim=1, keepdim=True))
        grads.append(torch.bmm(below.transpose(1, 2), delta))
        if layer:
            delta = torch.bmm(delta, params[layer].transpose(1, 2)) * (below > 0)
    return torch.cat([g.reshape(g.shape[0], -1) for g in reversed(grads)], dim=1)


def flatten(params: Params) -> torch.Tensor:
    """The parameters of each network in one row: (k, n), a copy."""
    return torch.cat([p.reshape(p.shape[0], -1) for p in params], dim=1)


def unflatten(x: torch.Tensor, shapes: Sequence[tuple[int, ...]]) -> Params:
    """Rows x (k, n) of flattened networks back into stacked (k, ...) tensors of ``shapes``
    (views of x where its layout allows, as it does for a contiguous x)."""
    sizes = [math.prod(shape) for shape in shapes]
    return [
        part.reshape(x.shape[0], *shape)
        for part, shape in zip(x.split(sizes, dim=1), shapes, strict=True)
    ]


class Adam:
    """Adam (Kingma and Ba, 2015, with the usual bias corrections and defaults) on one
    tensor of parameters, updated in place."""

    def __init__(
        self,
        x: torch.Tensor,
        lr: float,
        betas: tuple[float, float] = (0.9, 0.999),
        eps: float = 1e-8,
    ) -> None:
        self.x, self.lr, self.betas, self.eps = x, lr, betas, eps
        self.m = torch.zeros_like(x)
        self.v = torch.zeros_like(x)
        self.steps = 0

    def step(self, grad: torch.Tensor) -> None:
        b1, b2 = self.betas
        self.steps += 1
        self.m.lerp_(grad, 1.0 - b1)
        self.v.mul_(b2).addcmul_(grad, grad, value=1.0 - b2)
        denom = (self.v.sqrt() / math.sqrt(1.0 - b2**self.steps)).add_(self.eps)
        self.x.addcdiv_(self.m, denom, value=-self.lr / (1.0 - b1**self.steps))
