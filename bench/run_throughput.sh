#!/usr/bin/env bash
# End-to-end throughput: whole processes, PLY in and Draco (.drc) out at 8.5:1,
# pare with 2 threads and with 1, and meshoptimizer's simplifier (meshopt_baseline,
# reading and writing included), alternating run by run; prints each run and
# a table of medians with the ratios (meshoptimizer / pare, 2 threads / 1).
#
#   bench/run_throughput.sh [INPUT] [--runs 5] [--ratio 8.5] [--keep DIR]
#
# INPUT is a mesh file, or scalp_8m (default): the ch2better template's scalp
# (iso 25) resampled to 0.25 mm, about 8.3M triangles, made on first use in
# $PARE_BENCH_DATA (a few minutes and a few GB of memory).
# Whole-process wall times depend on the machine's load: the table gives CPU
# seconds and the load average too; run it on a quiet machine for the ratio.
# Environment: see scripts/inputs.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/inputs.sh"

in="scalp_8m"
if [[ $# -gt 0 && "$1" != -* ]]; then in="$1"; shift; fi
if [[ -f "$in" ]]; then
  path="$in"
else
  [[ "$in" == scalp_8m ]] || { echo "unknown input $in (scalp_8m or a mesh file)" >&2; exit 2; }
  path="$DATA/bench_scalp_8m.ply"
  if [[ ! -f "$path" ]]; then
    better="$(dirname "$CH2")/ch2better.nii.gz"
    [[ -f "$better" ]] || { echo "need $better: apt-get install mricron-data" >&2; exit 1; }
    mkdir -p "$DATA"
    echo "making $path" >&2
    "$PYTHON" "$BENCH_DIR/scripts/make_surface.py" "$better" 25 0.25 "$path" >&2
  fi
fi

[[ -x /usr/bin/time ]] || { echo "need GNU time: apt-get install time" >&2; exit 1; }
ensure_built cli/pare
[[ -x "$BUILD/bench/meshopt_baseline" ]] || \
  echo "note: no meshopt_baseline (apt-get install libmeshoptimizer-dev, then rebuild): pare only" >&2

exec "$PYTHON" "$BENCH_DIR/scripts/throughput.py" --build "$BUILD" --input "$path" "$@"
