"""Short runs' metrics, pinned across refactors: a refactor that changes no behaviour keeps
every line.

The expected lines were computed at commit 8935bcc, before explorers and query policies
became registry plugins; the same config and seed must keep giving them, line by line.
Main (lookahead + entropy) and random actions + random queries cover the built-ins that
draw from the run's generators. GLIB is left out: at 8935bcc its goal plans were bounded
by ``glib_timeout`` seconds alone (``glib_max_samples`` came later), so on a loaded
machine its runs then differed from one another. A change that alters these numbers on
purpose (a better learner) updates them here and says so: bootstrap ensemble members
did (docs/notes/2026-12-18-results-s12-bootstrap-members.md). Their bags of the initial
1 + 1 labelled atoms per predicate often hold one class, so the 0-transition classifiers,
and the operators learned through them from the demonstrations, change (5 operators
become 2); in this tiny budget (3 members, 200 iterations) `main` solves 2 and 4 of the
4 tasks at 6 and 9 transitions.

`main`'s lines also depend on the processor. Its entropy decisions sit close to the
threshold, and the BLAS libraries pick kernels by the processor, which round
differently; pinning the kernels (``ATEN_CPU_CAPABILITY``, ``MKL_CBWR``,
``OPENBLAS_CORETYPE``) does not make two platforms agree. So `main`'s pin is kept per
platform: the vendor, the instruction set torch reports, and OpenBLAS's core, since the
fits run on numpy, whose OpenBLAS picks its kernels by the core it detects, not by the
instruction set alone (apl.provenance.platform, which each run's build.json records;
docs/reproducing.md). An AMD EPYC of family 26 (Zen 5) reports AVX-512, but OpenBLAS
0.3.31 does not know that core and runs its Haswell kernels, where `main` solves 3 tasks
with 3 operators at 6 transitions instead of 2 with 4; forced onto the SkylakeX or
Cooperlake kernels it gives the AVX-512 pin's lines exactly, so that pin stands under
both of those cores. On a platform with no pin of its own, the test is skipped, and the
skip message prints the lines to pin. The random case draws no decision from the
classifiers' rounding, and it is the same everywhere.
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
AVX512_EPYC = [
    ((0, 0, 0, 6, 2), {}),
    ((3, 28, 0, 34, 4), {"Covers": 16, "HandEmpty": 4, "Holding": 8}),
    ((6, 46, 2, 52, 4), {"Covers": 32, "HandEmpty": 4, "Holding": 10}),
    ((9, 51, 4, 57, 2), {"Covers": 36, "HandEmpty": 5, "Holding": 10}),
]
PINNED: dict[str, dict[str, list[Any]]] = {
    "main": {
        "AuthenticAMD/AVX512/SkylakeX": AVX512_EPYC,
        "AuthenticAMD/AVX512/Cooperlake": AVX512_EPYC,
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
