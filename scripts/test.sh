#!/usr/bin/env bash
# The README's test command: installs what the tests need, builds, and runs
# every test twice, in a Release build and in an ASan + UBSan build of the
# same suite, meant to take at most 20 minutes on 2 idle cores from a fresh
# clone, builds included: the sanitizer build is -O1 with line tables only
# (-g1, what the sanitizers' reports need), and every target compiles its
# heavy third-party headers once (precompiled headers).
# A phase fails when any test fails or when it ran no test at all; the end
# prints each phase's count.
# CI (.ci/run) adds the TSan and fuzz legs after this.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps "${PARE_TEST_PACKAGES[@]}"
PARE_TEST_SUMMARY="$(mktemp)"
# Each phase's count, also when a later phase fails.
trap 'echo "== Summary"; cat "$PARE_TEST_SUMMARY"; rm -f "$PARE_TEST_SUMMARY"' EXIT

echo "== Node modules for the browser test (tests/browser, pinned by package-lock.json)"
(cd "$PARE_ROOT/tests/browser" && npm ci --no-audit --no-fund)
echo "== Node modules the daemon's page serves (server/web, pinned by package-lock.json; the build copies them)"
(cd "$PARE_ROOT/server/web" && npm ci --no-audit --no-fund)

echo "== Release build and tests"
# note: the options are explicit: scripts/demo.sh configures the same
# ./build without the tests, and a cached OFF would build and run nothing.
pare_build "$PARE_BUILD" -DCMAKE_BUILD_TYPE=Release -DPARE_BUILD_TESTS=ON -DPARE_BUILD_BENCH=OFF
pare_ctest "Release" "$PARE_BUILD/ctest.log" --test-dir "$PARE_BUILD" --output-on-failure --parallel "$(nproc)" \
  --timeout 900

echo "== ASan + UBSan build and tests"
pare_build "$PARE_BUILD-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DPARE_BUILD_TESTS=ON -DPARE_BUILD_BENCH=OFF -DPARE_SANITIZE=address,undefined
# note: alloc_dealloc_mismatch=0 because Debian's libdraco (not instrumented,
# not ours) frees with free() a block it got from operator new inside
# draco::EncodeRawSymbolsInternal; ASan's suppression files cannot name that report.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:alloc_dealloc_mismatch=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  pare_ctest "ASan + UBSan" "$PARE_BUILD-asan/ctest.log" --test-dir "$PARE_BUILD-asan" --output-on-failure \
  --parallel "$(nproc)" --timeout 1800
echo "All tests passed (Release, ASan + UBSan)."
