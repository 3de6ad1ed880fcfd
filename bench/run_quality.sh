#!/usr/bin/env bash
# Output quality of pare (normal criterion on/off) against vtkDecimatePro
# (PreserveTopology on), vtkQuadricDecimation, meshoptimizer, OpenMesh's
# quadric decimater and CGAL's Lindstrom-Turk edge collapse at equal output
# triangle counts: Hausdorff, mean and RMS distance, normal deviation,
# topology, pare's target_met, decimation seconds;
# one markdown table (columns explained in scripts/quality_table.py).
#
#   bench/run_quality.sh [INPUT] [--ratios 2,3.5,8.5] [--keep DIR]
#                        [--tools pare,meshopt,vtkpro,vtkquadric,openmesh,cgal]
#                        [--pare-extra "ARGS"] [--json-out FILE]
#
# INPUT is skin_1m (default) or skin_2m, or a path to a mesh file.
# Environment: see scripts/inputs.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/inputs.sh"

in="skin_1m"
if [[ $# -gt 0 && "$1" != -* ]]; then in="$1"; shift; fi
if [[ -f "$in" ]]; then path="$in"; else path="$(input_mesh "$in")"; fi

ensure_built cli/pare
[[ -x "$BUILD/bench/meshopt_baseline" ]] || \
  echo "note: no meshopt_baseline (apt-get install libmeshoptimizer-dev, then rebuild)" >&2
[[ -x "$BUILD/bench/openmesh_baseline" ]] || \
  echo "note: no openmesh_baseline (apt-get install libopenmesh-dev, then rebuild)" >&2
[[ -x "$BUILD/bench/cgal_baseline" ]] || \
  echo "note: no cgal_baseline (apt-get install libcgal-dev, then rebuild)" >&2

exec "$PYTHON" "$BENCH_DIR/scripts/quality_table.py" --build "$BUILD" --input "$path" "$@"
