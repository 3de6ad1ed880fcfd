#!/usr/bin/env bash
# Builds the libFuzzer targets (fuzz/, clang + ASan + UBSan) and runs each for a
# bounded time on its corpus, seeded by fuzz/make_seeds.cpp.
#
#   bash scripts/fuzz.sh [SECONDS] [TARGET...]
#
# SECONDS per target (default 60); TARGETs without the fuzz_ prefix (default
# all). Environment: PARE_FUZZ_BUILD (build dir, default ./build-fuzz),
# PARE_FUZZ_JOBS (targets run at once, default 1), PARE_FUZZ_NICE (default 15),
# PARE_FUZZ_EXTRA (more libFuzzer flags), PARE_FUZZ_SKIP (targets left out of
# the default all, space-separated).
# The corpus grows in $PARE_FUZZ_BUILD/corpus/<target>, crash reproducers land
# in $PARE_FUZZ_BUILD/artifacts/<target>/, logs in $PARE_FUZZ_BUILD/logs/.
# Exits 1 if any target found a crash, leak, timeout or out-of-memory.
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

seconds="${1:-60}"
shift || true
build="${PARE_FUZZ_BUILD:-$PARE_ROOT/build-fuzz}"
jobs="${PARE_FUZZ_JOBS:-1}"
nice_level="${PARE_FUZZ_NICE:-15}"
all_targets=(ply ply_stream stl obj drc draco_stream glb nifti nrrd dicom job_options job_request)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  for t in "${all_targets[@]}"; do
    case " ${PARE_FUZZ_SKIP:-} " in *" $t "*) echo "skipping fuzz_$t (PARE_FUZZ_SKIP)" ;; *) targets+=("$t") ;; esac
  done
fi

pare_install_deps "${PARE_FUZZ_PACKAGES[@]}"

echo "== Fuzz build (clang, libFuzzer, ASan + UBSan) in $build"
CC=clang CXX=clang++ nice -n "$nice_level" cmake -S "$PARE_ROOT" -B "$build" -G Ninja \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPARE_FUZZ=ON -DPARE_SANITIZE=address,undefined \
  -DPARE_BUILD_TESTS=OFF -DPARE_BUILD_BENCH=OFF >/dev/null
nice -n "$nice_level" cmake --build "$build" --parallel "$(nproc)" --target fuzz_all

# Bounds on every run: inputs up to 16 KB; one allocation over 256 MB or a
# process over 2 GB is a finding (a 16 KB file must not ask for that, even
# gzip-compressed: 16 KB x 1032 is 16 MB); one input may take at most 30 s.
# note: 30 s, not 10, because of a known slow unit inside Debian's libdraco:
# a texture-coordinate prediction reads its orientation count (up to 2^31)
# from the buffer unchecked and decodes that many bits, 5.7 s in Release and
# 10.7 s under ASan for a 1,152-byte .glb. It is bounded (256 MB, seconds),
# and pare cannot see the count without decoding the mesh itself.
# A unit is reported slow (a slow-unit-* file, which counts as a finding
# below) only past the same 30 s: libFuzzer's default of 10 s made that known
# unit a finding whenever two targets shared the two cores (CI, 10 s).
fuzz_flags=(-max_len=16384 -rss_limit_mb=2048 -malloc_limit_mb=256 -timeout=30 -report_slow_units=30
  -print_final_stats=1)
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:${ASAN_OPTIONS:-}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:${UBSAN_OPTIONS:-}"

# A finding stops libFuzzer; the reproducer is kept and the target restarts on
# its grown corpus for the rest of its time (at most 20 restarts), so one
# known slow input does not end a long run. The summary adds the runs up.
run_one() {
  local t="$1" corpus="$build/corpus/$1" art="$build/artifacts/$1/" log="$build/logs/$1.log"
  mkdir -p "$corpus" "$art" "$build/logs"
  : >"$log"
  local end=$((SECONDS + seconds)) findings=0 rc=0 left
  while left=$((end - SECONDS)); [ "$left" -gt 0 ]; do
    rc=0
    nice -n "$nice_level" "$build/fuzz/fuzz_$t" "${fuzz_flags[@]}" ${PARE_FUZZ_EXTRA:-} -max_total_time="$left" \
      -artifact_prefix="$art" "$corpus" "$build/fuzz/seeds/$t" >>"$log" 2>&1 || rc=$?
    [ "$rc" -eq 0 ] && break
    findings=$((findings + 1))
    [ "$findings" -ge 20 ] && break
  done
  echo "$findings" >"$log.findings"
}

mkdir -p "$build/logs"
stamp="$build/logs/.started"
touch "$stamp"
echo "== Fuzzing ${#targets[@]} target(s) for ${seconds}s each, $jobs at a time"
running=0
for t in "${targets[@]}"; do
  [ -x "$build/fuzz/fuzz_$t" ] || { echo "no target fuzz_$t" >&2; exit 2; }
  run_one "$t" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait

# One line per target from libFuzzer's own reports (summed over restarts).
failed=0
printf '%-13s %11s %7s %6s %6s %6s %6s %8s  %s\n' target execs exec/s cov ft corpus rss_mb findings result
for t in "${targets[@]}"; do
  log="$build/logs/$t.log"
  findings="$(cat "$log.findings")"
  last="$(grep -E '^#[0-9]+' "$log" | tail -n 1)"
  execs="$(awk '/^stat::number_of_executed_units:/ {n += $2} END {print n + 0}' "$log")"
  rate=$((execs / (seconds > 0 ? seconds : 1)))
  rss="$(awk '/^stat::peak_rss_mb:/ {if ($2 > m) m = $2} END {print m + 0}' "$log")"
  cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")"
  ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")"
  corp="$(find "$build/corpus/$t" -type f | wc -l)"
  result=ok
  if [ "$findings" != 0 ] || [ -n "$(find "$build/artifacts/$t" -type f -newer "$stamp")" ]; then
    result="FAILED (see $log)"
    failed=1
  fi
  printf '%-13s %11s %7s %6s %6s %6s %6s %8s  %s\n' "$t" "$execs" "$rate" "${cov:-?}" "${ft:-?}" "$corp" "$rss" \
    "$findings" "$result"
done
if [ "$failed" -ne 0 ]; then
  echo "Fuzzing found problems; reproducers:" >&2
  find "$build/artifacts" -type f -newer "$stamp" >&2
  exit 1
fi
echo "Fuzzing clean."
