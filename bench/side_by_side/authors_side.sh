#!/usr/bin/env bash
# The authors' side: their `main` on PickPlace1D through predicators_counts.py, seeds
# 123-125 (their launch config's first seeds), one run at a time.
#   bench/side_by_side/authors_side.sh PREDICATORS_CHECKOUT PYTHON OUT_ROOT TRANSITIONS MLP_MAX_ITR EVAL_AT [NAME=VALUE ...]
# Each run goes to OUT_ROOT/pred-s<seed> (cycles.jsonl, flags.json, their log.txt).
set -euo pipefail
checkout=$1 python=$2 root=$3 transitions=$4 itr=$5 eval_at=$6
shift 6
here="$(cd "$(dirname "$0")" && pwd)"
mkdir -p "$root"
for seed in 123 124 125; do
  nice -n 5 "$python" "$here/predicators_counts.py" --predicators "$checkout" --seed "$seed" \
    --transitions "$transitions" --mlp-max-itr "$itr" --eval-at "$eval_at" \
    --out "$root/pred-s$seed" "$@" >"$root/pred-s$seed.out" 2>&1
done
