# Shared by scripts/demo.sh, test.sh, tsan.sh and fuzz.sh: install Debian 12 packages and build.
set -euo pipefail

PARE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PARE_BUILD="${PARE_BUILD:-$PARE_ROOT/build}"

# What building `pare` itself needs (Open MPI is optional: --mpi is off without it).
PARE_BUILD_PACKAGES=(
  cmake ninja-build g++ pkg-config
  libtbb-dev libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev
  libcpp-httplib-dev libssl-dev
  zlib1g-dev
  libdraco-dev
  libgdcm-dev
)
# The demo's input: a real MRI head volume (Colin27), extracted by pare itself.
PARE_DEMO_PACKAGES=("${PARE_BUILD_PACKAGES[@]}" mricron-data)
# The test suite: GoogleTest, the real meshes and volumes it runs on, Draco's
# own tools (round trips), Open MPI (the --mpi tests), curl (the daemon's
# tests), and the browser test's chromium and node.
PARE_TEST_PACKAGES=(
  "${PARE_BUILD_PACKAGES[@]}"
  libgtest-dev curl
  libopenmpi-dev openmpi-bin
  assimp-testmodels mricron-data
  draco
  chromium nodejs
)
# npm ships inside NodeSource's nodejs but is a separate Debian package; asking
# apt for Debian's npm next to NodeSource's nodejs would be a conflict.
command -v npm >/dev/null 2>&1 || PARE_TEST_PACKAGES+=(npm)
# scripts/tsan.sh: the partition and pipeline tests, no browser.
PARE_TSAN_PACKAGES=("${PARE_BUILD_PACKAGES[@]}" libgtest-dev assimp-testmodels mricron-data)
# scripts/fuzz.sh: clang and its compiler-rt (libFuzzer, the sanitizers' runtimes).
PARE_FUZZ_PACKAGES=("${PARE_BUILD_PACKAGES[@]}" clang libclang-rt-14-dev)

# pare_install_deps PACKAGES...: installs those of them that are missing.
pare_install_deps() {
  local missing=()
  for p in "$@"; do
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

# pare_ctest NAME LOG [ctest options...]: runs ctest, its output also into
# LOG; fails when a test fails or when no test ran at all (a build configured
# without its tests must not pass as green). Prints "NAME: N tests passed".
pare_ctest() {
  local name="$1" log="$2"
  shift 2
  local rc=0
  ctest --no-tests=error "$@" 2>&1 | tee "$log" || rc=$?
  local count
  count="$(sed -n 's/.*tests passed, \([0-9]*\) tests\{0,1\} failed out of \([0-9]*\).*/\2/p' "$log" | tail -1)"
  if [ -z "$count" ] || [ "$count" -eq 0 ]; then
    echo "$name: FAILED, no test ran (ctest exit $rc)" >&2
    return 1
  fi
  if [ "$rc" -ne 0 ]; then
    echo "$name: FAILED (ctest exit $rc)" >&2
    return "$rc"
  fi
  echo "$name: $count tests passed" >>"$PARE_TEST_SUMMARY"
}
