# Shared by scripts/demo.sh and scripts/test.sh: install Debian 12 packages and build.
set -euo pipefail

PARE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PARE_BUILD="${PARE_BUILD:-$PARE_ROOT/build}"

# Build tools and libraries, and the real meshes the tests run on.
PARE_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libtbb-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev libgtest-dev
  assimp-testmodels
)
# The demo also makes its input: an MRI head (mricron-data) through VTK's marching cubes.
PARE_DEMO_PACKAGES=(python3 python3-numpy python3-vtk9 mricron-data)

# pare_install_deps [extra packages...]
pare_install_deps() {
  local missing=()
  for p in "${PARE_PACKAGES[@]}" "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  local sudo=""
  if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
  echo "Installing: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq || true
  $sudo apt-get install -y -qq "${missing[@]}"
}

# pare_build DIR [cmake options...]
pare_build() {
  local dir="$1"
  shift
  cmake -S "$PARE_ROOT" -B "$dir" -G Ninja "$@"
  cmake --build "$dir" --parallel "$(nproc)"
}
