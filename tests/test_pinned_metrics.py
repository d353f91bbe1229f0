"""Short runs' metrics, pinned across refactors (issue 18: "a test pins one short run's
metrics across the refactor").

The expected lines were computed at commit 8935bcc, before explorers and query policies
became registry plugins; the same config and seed must keep giving them, line by line.
Main (lookahead + entropy) and random actions + random queries cover the built-ins that
draw from the run's generators. GLIB is left out: at 8935bcc its goal plans were bounded
by ``glib_timeout`` seconds alone (``glib_max_samples`` came later), so on a loaded
machine its runs then differed from one another. A change that alters these numbers on
purpose (a better learner) updates them here and says so: bootstrap ensemble members
(issue 14, session 12) did. Their bags of the initial 1 + 1 labelled atoms per predicate
often hold one class, so the 0-transition classifiers, and the operators learned through
them from the demonstrations, changed (5 operators became 2); in this tiny budget (3
members, 200 iterations) `main` then solved none of the 4 tasks (since session 19's numpy
fits, 2 and 4 of them at 6 and 9 transitions).

`main`'s lines also depend on the processor. Its entropy decisions sit close to the
threshold, and the BLAS libraries pick kernels by instruction set, which round
differently: with torch's kernels, the AVX-512 Intel Xeon of session 13 and the AVX2 AMD
EPYC of session 14 agreed until 6 transitions, then differed by two queries at 9, and
pinning the kernels (``ATEN_CPU_CAPABILITY``, ``MKL_CBWR``, ``OPENBLAS_CORETYPE``) did not
make them agree. So `main`'s pin is kept per platform (vendor, the instruction set torch
reports and, since session 25, OpenBLAS's core: below). On a platform with no pin of its
own, the test is skipped, and the skip message prints the lines to pin. Session 19 moved
the ensemble's L-BFGS objective and the samplers' training from torch to numpy (a change
of rounding, checked by issue 13's learning check); its lines were pinned on the AVX-512
AMD EPYC it ran on, and the two older platforms' pins, made with torch's kernels, were
dropped rather than kept wrong. The random case draws no decision from the classifiers'
rounding, and it is the same everywhere.

Since session 19 the fits run on numpy, whose OpenBLAS picks its kernels by the core it
detects, not by the instruction set alone: session 25's AMD EPYC of family 26 (Zen 5)
reports AVX-512 like session 19's, but OpenBLAS 0.3.31 does not know that core and falls
back to its Haswell kernels, and `main` there solved 3 tasks with 3 operators at 6
transitions where the pin said 2 with 4 (the same at 3c04cf3, where the pin was made).
Forced onto OpenBLAS's SkylakeX or Cooperlake kernels (``OPENBLAS_CORETYPE``), the same
machine gives session 19's lines exactly, as it should if session 19's AVX-512 EPYC was a
Zen 3 or 4, which OpenBLAS runs on those kernels. So the platform (apl.provenance.platform, which
each run's build.json records) also names OpenBLAS's core, and session 19's pin stands
under both of those cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from reliability_support import apl, metrics

from apl import provenance

#: a short PickPlace1D run that solves some tasks: 9 transitions, 4 evaluation tasks
CONFIG = """\
transitions = 9
eval_tasks = 4
max_trajs = 10
sampler_iterations = 200

[classifier_options]
max_iter = 200
n_members = 3
"""

#: per metrics line: (transitions, query cost, solved, labelled atoms, operators) and the
#: queries per predicate
SESSION_19_ZEN4 = [
    ((0, 0, 0, 6, 2), {}),
    ((3, 28, 0, 34, 4), {"Covers": 16, "HandEmpty": 4, "Holding": 8}),
    ((6, 46, 2, 52, 4), {"Covers": 32, "HandEmpty": 4, "Holding": 10}),
    ((9, 51, 4, 57, 2), {"Covers": 36, "HandEmpty": 5, "Holding": 10}),
]
PINNED: dict[str, dict[str, list[Any]]] = {
    "main": {
        "AuthenticAMD/AVX512/SkylakeX": SESSION_19_ZEN4,
        "AuthenticAMD/AVX512/Cooperlake": SESSION_19_ZEN4,
        "AuthenticAMD/AVX512/Haswell": [
            ((0, 0, 0, 6, 2), {}),
            ((3, 28, 0, 34, 4), {"Covers": 16, "HandEmpty": 4, "Holding": 8}),
            ((6, 46, 3, 52, 3), {"Covers": 32, "HandEmpty": 4, "Holding": 10}),
            ((9, 51, 3, 57, 3), {"Covers": 34, "HandEmpty": 6, "Holding": 11}),
        ],
    },
    "random": {
        "any": [
            ((0, 0, 0, 6, 2), {}),
            ((3, 9, 0, 15, 6), {"Covers": 6, "Holding": 3}),
            ((6, 17, 0, 23, 3), {"Covers": 12, "Holding": 5}),
            ((9, 23, 0, 29, 4), {"Covers": 14, "HandEmpty": 2, "Holding": 7}),
        ],
    },
}


OPTIONS = {
    "main": ["--approach", "main"],
    "random": ["--explorer", "random", "--query-policy", "random"],
}
EXTRA = {"main": "", "random": "random_query_p = 0.3\n"}


@pytest.mark.parametrize("case", sorted(PINNED))
def test_a_short_run_gives_its_pinned_metrics(case: str, tmp_path: Path) -> None:
    config = tmp_path / "config.toml"
    config.write_text(EXTRA[case] + CONFIG)
    run = tmp_path / "run"
    result = apl("learn", "--config", config, "--out", run, "--json", *OPTIONS[case])
    assert result.returncode == 0, result.stderr[-2000:]
    got = [
        (
            (r["transitions"], r["query_cost"], r["solved"], r["labelled_atoms"], r["operators"]),
            r["queries_per_predicate"],
        )
        for r in metrics(run)
    ]
    pins = PINNED[case]
    expected = pins.get("any", pins.get(provenance.platform()))
    if expected is None:
        pytest.skip(f"no {case} pin for platform {provenance.platform()}; its lines here: {got}")
    assert got == expected
