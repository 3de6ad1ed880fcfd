#!/usr/bin/env bash
# pare (CLI, normal criterion on/off) against vtkDecimatePro (PreserveTopology
# on/off) and meshoptimizer on one fixed input at 2:1 and 8.5:1; prints one
# markdown table (medians of 3 runs; columns explained in scripts/run_baselines.py).
#
#   bench/run_baselines.sh [INPUT] [--ratios 2,8.5] [--runs 3] [--with-quadric]
#                          [--with-sloppy] [--keep DIR] [--json-out FILE]
#
# INPUT is skin_1m (default) or skin_2m, or a path to a mesh file.
# Environment: see scripts/inputs.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/inputs.sh"

in="skin_1m"
if [[ $# -gt 0 && "$1" != -* ]]; then in="$1"; shift; fi
if [[ -f "$in" ]]; then path="$in"; else path="$(input_mesh "$in")"; fi

[[ -x /usr/bin/time ]] || { echo "need GNU time: apt-get install time" >&2; exit 1; }
ensure_built cli/pare
[[ -x "$BUILD/bench/meshopt_baseline" ]] || \
  echo "note: no meshopt_baseline (apt-get install libmeshoptimizer-dev, then rebuild)" >&2

exec "$PYTHON" "$BENCH_DIR/scripts/run_baselines.py" --build "$BUILD" --input "$path" "$@"
