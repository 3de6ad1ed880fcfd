#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test twice: a Release
# build, then an ASan + UBSan build of the same suite.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps

echo "== Release build and tests"
pare_build "$PARE_BUILD" -DCMAKE_BUILD_TYPE=Release -DPARE_BUILD_BENCH=OFF
ctest --test-dir "$PARE_BUILD" --output-on-failure --parallel "$(nproc)" --timeout 900

echo "== ASan + UBSan build and tests"
pare_build "$PARE_BUILD-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPARE_BUILD_BENCH=OFF \
  -DPARE_SANITIZE=address,undefined
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$PARE_BUILD-asan" --output-on-failure --parallel "$(nproc)" --timeout 1800
echo "All tests passed."
