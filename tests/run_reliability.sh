#!/usr/bin/env bash
# The reliability checks beyond the normal test run (issue 7), each printing its figures:
#   tsan   - the concurrency tests (readers during a writer) under ThreadSanitizer
#   fuzz   - every libFuzzer harness (clang, ASan + UBSan) for FUZZ_SECONDS each, seeded
#            from tests/fuzz/corpus; new crashes are written to build-fuzz/crashes. The Assimp
#            harness (assimp_fuzzer: glTF, GLB, 3MF, COLLADA, FBX) runs only in the long form,
#            FUZZ_SECONDS >= 300, or with FUZZ_ASSIMP=1 (FUZZ_ASSIMP=0 keeps it off). Debian's
#            Assimp is not built for fuzzing and crashes on some malformed FBX, COLLADA and 3MF
#            files, so that harness runs in libFuzzer's fork mode, goes on past crashes, and
#            only reports them (build-fuzz/crashes/assimp-*, to be read: a crash whose stack is
#            in shapedb's read_assimp.cc is ours); FUZZ_ASSIMP_STRICT=1 makes them fail the run.
#            The short CI run never reaches Assimp: the mesh harness reads only shapedb's own
#            formats (ParseMesh does not dispatch sniffed content to Assimp).
#   kill   - the SIGKILL test with KILLS kills
#   faults - the fault-injection scenarios with FAULT_ROUNDS rounds per kind
# Short forms run in CI (.ci/run); the long forms are the same with bigger numbers:
#   KILLS=500 FAULT_ROUNDS=60 FUZZ_SECONDS=600 bash tests/run_reliability.sh all
# (which includes the Assimp harness).
set -euo pipefail
cd "$(dirname "$0")/.."
WHAT=${1:-all}
FUZZ_SECONDS=${FUZZ_SECONDS:-60}
KILLS=${KILLS:-100}
FAULT_ROUNDS=${FAULT_ROUNDS:-10}
JOBS=${JOBS:-2}
if [ -z "${FUZZ_ASSIMP:-}" ]; then
  FUZZ_ASSIMP=0
  [ "$FUZZ_SECONDS" -ge 300 ] && FUZZ_ASSIMP=1
fi

want() { [ "$WHAT" = all ] || [ "$WHAT" = "$1" ]; }

if want tsan; then
  cmake -S . -B build-tsan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHAPEDB_SANITIZE=thread -DSHAPEDB_BUILD_BENCH=OFF >/dev/null
  cmake --build build-tsan -j"$JOBS" --target concurrency_tests
  start=$(date +%s)
  # TBB's scheduler is not instrumented; the tests pin it to one thread under TSan (see
  # tests/tsan_environment.cc), so every reported race is between our own threads.
  TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 report_signal_unsafe=0 suppressions=$PWD/tests/tsan.supp" \
    build-tsan/tests/concurrency_tests --gtest_filter='*Concurrency*:*WhileAWriterWorks*' --gtest_repeat="${TSAN_REPEAT:-3}"
  echo "[tsan] concurrency tests x${TSAN_REPEAT:-3}: $(( $(date +%s) - start )) s, 0 reports (a report fails the run)"
fi

if want fuzz; then
  if ! command -v clang++ >/dev/null || [ ! -e /usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/libclang_rt.fuzzer-x86_64.a ]; then
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
    $SUDO apt-get update && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends clang libclang-rt-14-dev
  fi
  CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSHAPEDB_FUZZ=ON \
    -DSHAPEDB_BUILD_BENCH=OFF -DSHAPEDB_BUILD_TESTS=ON >/dev/null
  fuzzers="mesh_fuzzer cla_fuzzer records_fuzzer server_fuzzer"
  [ "$FUZZ_ASSIMP" = 1 ] && fuzzers="$fuzzers assimp_fuzzer"
  cmake --build build-fuzz -j"$JOBS" --target $fuzzers
  rm -rf build-fuzz/crashes && mkdir -p build-fuzz/crashes
  for target in mesh cla records server; do
    work=build-fuzz/corpus-$target
    mkdir -p "$work"
    # The server harness first makes and builds a small database (instrumented, about a
    # minute), which libFuzzer counts in its time: it gets that minute on top.
    seconds=$FUZZ_SECONDS
    [ "$target" = server ] && seconds=$((FUZZ_SECONDS + 90))
    UBSAN_OPTIONS=halt_on_error=1 ASAN_OPTIONS=detect_leaks=1 \
      build-fuzz/tests/${target}_fuzzer "$work" tests/fuzz/corpus/$target -max_total_time="$seconds" \
      -rss_limit_mb=2048 -max_len=65536 -artifact_prefix=build-fuzz/crashes/$target- -print_final_stats=1 2>&1 \
      | grep -E "stat::number_of_executed_units|stat::new_units_added|ERROR|SUMMARY|Done" || true
    # Crashes, leaks, timeouts and out-of-memory inputs fail the run; slow units (inputs
    # slower than 10 s, which libFuzzer also writes out) are only reported.
    ls build-fuzz/crashes/$target-slow-unit-* 2>/dev/null | sed 's/^/[fuzz] slow input: /' >&2 || true
    if ls build-fuzz/crashes/$target-crash-* build-fuzz/crashes/$target-leak-* build-fuzz/crashes/$target-timeout-* \
       build-fuzz/crashes/$target-oom-* >/dev/null 2>&1; then
      echo "[fuzz] $target: crashing inputs in build-fuzz/crashes" >&2
      exit 1
    fi
  done
  if [ "$FUZZ_ASSIMP" = 1 ]; then
    work=build-fuzz/corpus-assimp
    mkdir -p "$work"
    UBSAN_OPTIONS=halt_on_error=1 ASAN_OPTIONS=detect_leaks=1 \
      build-fuzz/tests/assimp_fuzzer "$work" tests/fuzz/corpus/assimp -max_total_time="$FUZZ_SECONDS" \
      -fork=1 -ignore_crashes=1 -ignore_timeouts=1 -ignore_ooms=1 \
      -rss_limit_mb=2048 -max_len=65536 -artifact_prefix=build-fuzz/crashes/assimp- 2>&1 \
      | grep -E "INFO: fuzzed for|crashes:|ERROR|SUMMARY|Done" || true
    found=$(ls build-fuzz/crashes/assimp-crash-* build-fuzz/crashes/assimp-leak-* build-fuzz/crashes/assimp-timeout-* \
            build-fuzz/crashes/assimp-oom-* 2>/dev/null | wc -l)
    if [ "$found" -gt 0 ]; then
      echo "[fuzz] assimp: $found failing inputs in build-fuzz/crashes/assimp-* (Debian's Assimp is expected to" \
           "crash on some; replay one with build-fuzz/tests/assimp_fuzzer FILE to see whose stack it is)" >&2
      [ "${FUZZ_ASSIMP_STRICT:-0}" = 1 ] && exit 1
    fi
  fi
fi

if want kill; then
  [ -x build/tests/crash_tests ] || bash scripts/build.sh
  SHAPEDB_KILLS=$KILLS build/tests/crash_tests
fi

if want faults; then
  [ -x build/tests/fault_injection_tests ] || bash scripts/build.sh
  SHAPEDB_FAULT_ROUNDS=$FAULT_ROUNDS build/tests/fault_injection_tests
fi
