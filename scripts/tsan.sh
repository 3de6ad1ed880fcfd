#!/usr/bin/env bash
# The parallel pipeline's tests (partition, pipeline) under TSan; CI's second leg.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

pare_install_deps "${PARE_TSAN_PACKAGES[@]}"

echo "== TSan build and the parallel pipeline's tests (partition, pipeline)"
# note: -Wno-error=tsan because GCC warns that TSan cannot model
# std::atomic_thread_fence, which the temporaries registry's seqlock read
# (core/src/temp_files.cpp, the signal handler's side) needs; the warning
# stays visible, and the fence stays, under PARE_STRICT.
cmake -S "$PARE_ROOT" -B "$PARE_BUILD-tsan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS="-Wno-error=tsan" -DPARE_BUILD_BENCH=OFF \
  -DPARE_SANITIZE=thread -DPARE_STRICT="${PARE_STRICT:-OFF}"
cmake --build "$PARE_BUILD-tsan" --parallel "$(nproc)" --target test_partition test_pipeline pare
# note: Debian's libtbb.so is not built with TSan, so TSan cannot see oneTBB's
# own synchronization and reports hand-overs between a task and its caller
# (see scripts/tsan.supp). Those reports are counted and kept; a report with no
# oneTBB frame or thread in it fails the run. The 1.3M-triangle thread-count
# test is left to the other two runs (it takes many minutes under TSan), and
# so is the spilled-chunks byte test: 1.5 s in Release, but over 7 minutes
# under TSan, nearly all inside TSan's own race bookkeeping
# (__tsan::FindRacyAddress) for the oneTBB hand-overs it cannot see; and so,
# for the same reason, are the two .pdrc streaming tests since the seam pass
# runs as parallel chunks (over 8 minutes each, 82% in FindRacyAddress, every
# report so far inside oneTBB). The --memory test of the seam pass's points
# spills too (over 10 minutes under TSan); its in-memory twin runs here. So
# does the streamed OBJ/STL test (--memory 1G): 92 s under TSan before the
# seam pass took the first pass's points, over 600 s since, as more memory
# crosses the oneTBB hand-overs TSan cannot see; Release and ASan run it.
tsan_logs="$PARE_BUILD-tsan/tsan-logs"
rm -rf "$tsan_logs" && mkdir -p "$tsan_logs"
TSAN_OPTIONS="halt_on_error=0:exitcode=0:suppressions=$PARE_ROOT/scripts/tsan.supp:log_path=$tsan_logs/tsan" \
  ctest --test-dir "$PARE_BUILD-tsan" --output-on-failure --parallel "$(nproc)" --timeout 1800 \
  -R '^(Pipeline|DecimateChunks|PlanChunks|TriangleStore|Modes/StreamOutput)\.' -E 'DefaultChunkSizeDoesNotDependOnThreads|SpilledChunksGiveTheSameBytesAsChunksInMemory|StreamOutput.ChunksAreWrittenAsTheSeamPassFinishesThem|UnderMemoryTheSeamPassGetsThePointsOnlyWhileTheyFitAnEighth|StreamedObjAndAsciiStlDecimateAsTheirInCoreMeshes'
{ cat "$tsan_logs"/tsan.* 2>/dev/null || true; } | awk 'BEGIN { RS = "==================" }
  /WARNING: ThreadSanitizer/ { n++; if ($0 !~ /tbb/) { bad++; print } }
  END { printf "TSan: %d report(s) inside oneTBB task hand-overs, %d elsewhere\n", n - bad, bad; exit bad > 0 }'
