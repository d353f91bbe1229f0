"""Forward and backward passes of stacked ReLU MLPs, written out in numpy.

The ensemble's members (plugins/classifiers/neural.py) and the samplers' restarts
(apl/learning/sampler_learning.py) are k small networks trained together, their weights
stacked into (k, in, out) and biases into (k, 1, out). Both differentiate by hand, since
for networks this small autograd's bookkeeping costs as much as the arithmetic
(docs/notes/2026-12-21-performance-s19-numpy-fits.md); they differ only in the loss on
the last layer's output, so each computes its own output gradient and hands it to :func:`backward`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def forward(params: Sequence[np.ndarray], X: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
    """The hidden layers' activations (the input first) and the last layer's output
    (k, n, out), for rows X (n, d), shared by every network, or (k, n, d), one set each."""
    hidden = [X]
    for layer in range(0, len(params) - 2, 2):
        z = hidden[-1] @ params[layer]
        z += params[layer + 1]
        hidden.append(np.maximum(z, 0.0, out=z))
    out = hidden[-1] @ params[-2]
    out += params[-1]
    return hidden, out


def backward(
    params: Sequence[np.ndarray], hidden: Sequence[np.ndarray], delta: np.ndarray
) -> list[np.ndarray]:
    """The gradient with respect to each of ``params``, in their order, given
    :func:`forward`'s activations and the loss's gradient ``delta`` (k, n, out) with
    respect to the last layer's output."""
    grads: list[np.ndarray] = []
    for layer in range(len(params) - 2, -1, -2):
        below = hidden[layer // 2]
        grads.append(delta.sum(axis=-2, keepdims=True))
        grads.append((below.T if below.ndim == 2 else below.transpose(0, 2, 1)) @ delta)
        if layer:
            delta = (delta @ params[layer].transpose(0, 2, 1)) * (below > 0)
    return grads[::-1]
