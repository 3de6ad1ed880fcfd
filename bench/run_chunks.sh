#!/usr/bin/env bash
# The whole job (binary PLY in, decimated PLY out) in one chunk and in chunks,
# with 1 and 2 threads, and how dense the output stays along the chunk seams.
#
#   bench/run_chunks.sh [INPUT...] [--ratio R] [--runs N] [--memory SIZE] [--budget-only]
#
# --memory adds a third mode, "budget": chunked, spilled and in waves within
# SIZE (e.g. 1G), the out-of-core path; --budget-only runs that mode alone (a
# 30M input in one chunk needs ~4 GB). skin_30m: bench/scripts/tile_mesh.py.
#
# INPUT: skin_1m (default), skin_2m, skin_10m or a mesh path. One line per case:
#   input tris_in tris_out threads chunks wall_s (median of N) mtris_per_s peak_rss_mb same_bytes
# then, per input, the seam band density of the chunked output (pare_seam_density).
# Uses GNU time for wall and peak memory. Environment: see scripts/inputs.sh.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/scripts/inputs.sh"

ratio=8.5
runs=3
memory=""
modes=(one chunked)
inputs=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ratio) ratio="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --memory) memory="$2"; modes+=(budget); shift 2 ;;
    --budget-only) budget_only=1; shift ;;
    *) inputs+=("$1"); shift ;;
  esac
done
[[ ${#inputs[@]} -gt 0 ]] || inputs=(skin_1m)
if [[ -n "${budget_only:-}" ]]; then
  [[ -n "$memory" ]] || { echo "--budget-only needs --memory" >&2; exit 2; }
  modes=(budget)
fi
ensure_built cli/pare bench/pare_seam_density
pare="$BUILD/cli/pare"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

for in in "${inputs[@]}"; do
  if [[ -f "$in" ]]; then path="$in"; else path="$(input_mesh "$in")"; fi
  name="$(basename "$path" .ply)"
  first_bytes=""
  for mode in "${modes[@]}"; do
    for threads in 1 2; do
      extra=()
      [[ $mode == one ]] && extra=(--chunk-triangles 0)
      [[ $mode == budget ]] && extra=(--memory "$memory" --temp-dir "$tmp")
      walls=()
      peak=0
      for ((r = 0; r < runs; ++r)); do
        /usr/bin/time -f "%e %M" -o "$tmp/time" "$pare" decimate "$path" -o "$tmp/out.ply" --ratio "$ratio" \
          --threads "$threads" -q --report "$tmp/report.json" "${extra[@]}"
        read -r wall kb < "$tmp/time"
        walls+=("$wall")
        (( kb > peak )) && peak=$kb
      done
      wall="$(printf '%s\n' "${walls[@]}" | median)"
      read -r tin tout chunks < <("$PYTHON" -c "import json,sys; r=json.load(open(sys.argv[1])); print(r['input_triangles'], r['output_triangles'], r['chunks'])" "$tmp/report.json")
      sum="$(md5sum < "$tmp/out.ply" | cut -d' ' -f1)"
      same="-"
      if [[ $mode == chunked ]]; then
        if [[ $threads == 1 ]]; then first_bytes="$sum"; cp "$tmp/out.ply" "$tmp/chunked.ply"; chunk_size="$("$PYTHON" -c "import json,sys; print(json.load(open(sys.argv[1]))['chunk_triangles'])" "$tmp/report.json")"
        else same=$([[ "$sum" == "$first_bytes" ]] && echo yes || echo no); fi
      fi
      printf 'input=%s tris_in=%s tris_out=%s mode=%s threads=%s chunks=%s wall_s=%s mtris_per_s=%.3f peak_rss_mb=%.0f same_bytes_as_1_thread=%s\n' \
        "$name" "$tin" "$tout" "$mode" "$threads" "$chunks" "$wall" "$(awk -v t="$tin" -v w="$wall" 'BEGIN {print t / w / 1e6}')" \
        "$(awk -v k="$peak" 'BEGIN {print k / 1024}')" "$same"
    done
  done
  # The seams are re-planned from the input with the chunk size the run reported.
  [[ -f "$tmp/chunked.ply" ]] || continue
  printf 'input=%s seams: %s\n' "$name" "$("$BUILD/bench/pare_seam_density" "$path" "$tmp/chunked.ply" --chunk-triangles "$chunk_size")"
done
