"""One thread for apl's small models, in torch and in numpy's BLAS.

The predicate classifiers and samplers are tiny MLPs trained full batch; their tensors are
too small for intra-op parallelism to pay, and on a two-core machine a second thread
competes with everything else on the machine (the loop's background evaluation, a fit's
forked half). Measured here (2 cores, shared): fitting a sampler on 83 rows took 1.1-6.5 s
with two torch threads and 0.6-1.1 s with one; one ensemble prediction for 4 atoms took
2.6-5.3 ms with two threads and 0.06-0.18 ms with one. The ensemble's L-BFGS objective is
numpy (plugins/classifiers/neural.py), whose OpenBLAS starts one thread per core for a
(180, 32) by (32, 32) product. Training runs inside :func:`single_thread`, which costs
about 10 microseconds and restores the caller's settings afterwards.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache

import torch
from threadpoolctl import ThreadpoolController


@cache
def _blas() -> ThreadpoolController:
    """The process's BLAS libraries, looked up once (a lookup takes about 0.3 ms)."""
    return ThreadpoolController()


@contextmanager
def single_thread() -> Iterator[None]:
    """Run torch and numpy's BLAS on one thread inside the block."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        with _blas().limit(limits=1, user_api="blas"):
            yield
    finally:
        torch.set_num_threads(before)
