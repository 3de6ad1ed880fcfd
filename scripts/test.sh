#!/usr/bin/env bash
# Installs what the tests need, builds, and runs every test twice: a Release
# build, then an ASan + UBSan build of the same suite; then the parallel
# pipeline's tests under TSan, and every fuzzer for a short while.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps "${PARE_FUZZ_PACKAGES[@]}"

echo "== Node modules for the browser test (tests/browser, pinned by package-lock.json)"
(cd "$PARE_ROOT/tests/browser" && npm ci --no-audit --no-fund)

echo "== Release build and tests"
pare_build "$PARE_BUILD" -DCMAKE_BUILD_TYPE=Release -DPARE_BUILD_BENCH=OFF
ctest --test-dir "$PARE_BUILD" --output-on-failure --parallel "$(nproc)" --timeout 900

echo "== ASan + UBSan build and tests"
pare_build "$PARE_BUILD-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPARE_BUILD_BENCH=OFF \
  -DPARE_SANITIZE=address,undefined
# note: alloc_dealloc_mismatch=0 because Debian's libdraco (not instrumented,
# not ours) frees with free() a block it got from operator new inside
# draco::EncodeRawSymbolsInternal; ASan's suppression files cannot name that report.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:alloc_dealloc_mismatch=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir "$PARE_BUILD-asan" --output-on-failure --parallel "$(nproc)" --timeout 1800

echo "== TSan build and the parallel pipeline's tests (partition)"
cmake -S "$PARE_ROOT" -B "$PARE_BUILD-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPARE_BUILD_BENCH=OFF \
  -DPARE_SANITIZE=thread
cmake --build "$PARE_BUILD-tsan" --parallel "$(nproc)" --target test_partition pare
# note: Debian's libtbb.so is not built with TSan, so TSan cannot see oneTBB's
# own synchronization and reports hand-overs between a task and its caller
# (see scripts/tsan.supp). Those reports are counted and kept; a report with no
# oneTBB frame or thread in it fails the run. The 1.3M-triangle thread-count
# test is left to the other two runs (it takes many minutes under TSan).
tsan_logs="$PARE_BUILD-tsan/tsan-logs"
rm -rf "$tsan_logs" && mkdir -p "$tsan_logs"
TSAN_OPTIONS="halt_on_error=0:exitcode=0:suppressions=$PARE_ROOT/scripts/tsan.supp:log_path=$tsan_logs/tsan" \
  ctest --test-dir "$PARE_BUILD-tsan" --output-on-failure --parallel "$(nproc)" --timeout 1800 \
  -R '^(Pipeline|DecimateChunks|PlanChunks|TriangleStore|Modes/StreamOutput)\.' -E 'DefaultChunkSizeDoesNotDependOnThreads'
{ cat "$tsan_logs"/tsan.* 2>/dev/null || true; } | awk 'BEGIN { RS = "==================" }
  /WARNING: ThreadSanitizer/ { n++; if ($0 !~ /tbb/) { bad++; print } }
  END { printf "TSan: %d report(s) inside oneTBB task hand-overs, %d elsewhere\n", n - bad, bad; exit bad > 0 }'

echo "== Fuzz smoke run: every reader's fuzzer for ${PARE_FUZZ_SECONDS:-60} s"
PARE_FUZZ_BUILD="$PARE_BUILD-fuzz" PARE_FUZZ_JOBS="$(nproc)" bash "$PARE_ROOT/scripts/fuzz.sh" "${PARE_FUZZ_SECONDS:-60}"
echo "All tests passed."
