# Shared by scripts/demo.sh and scripts/test.sh: install Debian 12 packages and build.
set -euo pipefail

PARE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PARE_BUILD="${PARE_BUILD:-$PARE_ROOT/build}"

# Build tools and libraries, and the real meshes the tests run on.
PARE_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libtbb-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev libgtest-dev
  libcpp-httplib-dev libssl-dev curl
  zlib1g-dev
  libopenmpi-dev openmpi-bin
  assimp-testmodels mricron-data
  libdraco-dev draco
  libgdcm-dev
  chromium nodejs
)
# npm ships inside NodeSource's nodejs but is a separate Debian package; asking
# apt for Debian's npm next to NodeSource's nodejs would be a conflict.
command -v npm >/dev/null 2>&1 || PARE_PACKAGES+=(npm)
# scripts/fuzz.sh: clang and its compiler-rt (libFuzzer, the sanitizers' runtimes).
PARE_FUZZ_PACKAGES=(clang libclang-rt-14-dev)
# The demo's input: a real MRI head volume (Colin27), extracted by pare itself.
PARE_DEMO_PACKAGES=(mricron-data)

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
  # PARE_STRICT=ON (CI) makes every warning an error.
  cmake -S "$PARE_ROOT" -B "$dir" -G Ninja -DPARE_STRICT="${PARE_STRICT:-OFF}" "$@"
  cmake --build "$dir" --parallel "$(nproc)"
}
