#!/usr/bin/env bash
# apl's side of the side-by-side: `main` on pickplace1d, seeds 0-2, one run at a time.
#   bench/side_by_side/apl_side.sh OUT_ROOT TRANSITIONS EVAL_EVERY [CONFIG.toml|-] [APL_LEARN_FLAGS...]
# Each run goes to OUT_ROOT/apl-s<seed> (its log beside it). CONFIG.toml, when given and
# not "-", is passed with --config, so a preset of the authors' settings is one file;
# any further arguments go to `apl learn` as they are. APL names the `apl` to run (default:
# this checkout's .venv/bin/apl); PYTHONPATH=CLONE runs a clean clone's code with it.
set -euo pipefail
root=$1 transitions=$2 every=$3
shift 3
extra=()
if [ $# -gt 0 ]; then
  [ "$1" != "-" ] && extra+=(--config "$1")
  shift
fi
extra+=("$@")
apl=${APL:-"$(cd "$(dirname "$0")/../.." && pwd)/.venv/bin/apl"}
mkdir -p "$root"
for seed in 0 1 2; do
  nice -n 5 "$apl" learn --domain pickplace1d --approach main --transitions "$transitions" \
    --seed "$seed" --eval-every "$every" --tasks 50 ${extra[@]+"${extra[@]}"} \
    --out "$root/apl-s$seed" >"$root/apl-s$seed.log" 2>&1
done
