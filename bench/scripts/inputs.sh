# Sourced by the bench run scripts: locations, the build, and the fixed inputs.
#
# Environment (all optional):
#   PARE_BUILD_DIR   build tree with the benches (default: REPO/../build-bench);
#                    configured and built here when a program is missing
#   PARE_BENCH_DATA  directory of the input meshes (default: REPO/../data)
#   PYTHON           a python3 with vtk 9 and numpy (default: /usr/bin/python3)
#
# Inputs are isosurfaces of the ch2 template from Debian's mricron-data
# (/usr/share/mricron/templates/ch2.nii.gz), made by make_surface.py:
#   skin_1m  iso 25, spacing 0.9 mm,  sigma 0.7 mm   1,067,076 triangles
#   skin_2m  iso 25, spacing 0.63 mm, sigma 0.7 mm   2,190,844 triangles
#   skin_10m iso 25, spacing 0.29 mm, sigma 0.7 mm  10,435,902 triangles (~7 GB and minutes to make)
# An existing DATA/NAME.ply is used as is; otherwise DATA/bench_NAME.ply is
# used, and made first when missing.

BENCH_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
REPO="$(cd "$BENCH_DIR/.." && pwd)"
BUILD="$(realpath -m "${PARE_BUILD_DIR:-$REPO/../build-bench}")"
DATA="$(realpath -m "${PARE_BENCH_DATA:-$REPO/../data}")"
PYTHON="${PYTHON:-/usr/bin/python3}"
CH2="${PARE_CH2:-/usr/share/mricron/templates/ch2.nii.gz}"

# ensure_built PROGRAM...: paths relative to the build tree, e.g. cli/pare.
ensure_built() {
  local missing=0 p
  for p in "$@"; do [[ -x "$BUILD/$p" ]] || missing=1; done
  if [[ $missing == 1 || -n "${PARE_REBUILD:-}" ]]; then
    cmake -S "$REPO" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release \
      -DPARE_BUILD_TESTS=OFF -DPARE_BUILD_BENCH=ON >&2
    cmake --build "$BUILD" >&2
  fi
  for p in "$@"; do
    [[ -x "$BUILD/$p" ]] || { echo "missing $BUILD/$p after the build" >&2; return 1; }
  done
}

# input_mesh NAME: prints the path of the input mesh NAME, making it if needed.
input_mesh() {
  local name="$1" spacing
  case "$name" in
    skin_1m) spacing=0.9 ;;
    skin_2m) spacing=0.63 ;;
    skin_10m) spacing=0.29 ;;
    *) echo "unknown input $name (skin_1m, skin_2m, skin_10m)" >&2; return 1 ;;
  esac
  if [[ -f "$DATA/$name.ply" ]]; then echo "$DATA/$name.ply"; return; fi
  local out="$DATA/bench_$name.ply"
  if [[ ! -f "$out" ]]; then
    [[ -f "$CH2" ]] || { echo "need $CH2: apt-get install mricron-data" >&2; return 1; }
    mkdir -p "$DATA"
    echo "making $out" >&2
    "$PYTHON" "$BENCH_DIR/scripts/make_surface.py" "$CH2" 25 "$spacing" "$out" --sigma 0.7 >&2
  fi
  echo "$out"
}
