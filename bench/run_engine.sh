#!/usr/bin/env bash
# Times pare::engine::decimate alone (pare_engine_bench) on the fixed inputs.
#
#   bench/run_engine.sh [INPUT...] [-- BENCH_OPTIONS]
#
# INPUT is skin_1m (default) or skin_2m, or a path to a mesh file. Options after
# -- go to pare_engine_bench (--ratios 2,8.5 --normal both|on|off --runs 5 --warmup 0).
# One line per case on stdout; see bench/README.md. Environment: see scripts/inputs.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/inputs.sh"

inputs=()
while [[ $# -gt 0 ]]; do
  if [[ "$1" == "--" ]]; then shift; break; fi
  inputs+=("$1"); shift
done
[[ ${#inputs[@]} -gt 0 ]] || inputs=(skin_1m)

ensure_built bench/pare_engine_bench
for in in "${inputs[@]}"; do
  if [[ -f "$in" ]]; then path="$in"; else path="$(input_mesh "$in")"; fi
  "$BUILD/bench/pare_engine_bench" "$path" "$@"
done
