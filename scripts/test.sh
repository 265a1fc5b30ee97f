#!/usr/bin/env bash
# Sets up a fresh machine (Debian packages), builds everything and runs the whole test suite
# (GoogleTest + pytest, registered with ctest), then runs it again under sanitizers:
#   1. release  build/       Release, everything (library, tool, tests, Python, benchmarks), ctest
#   2. asan     build-asan/  AddressSanitizer + UndefinedBehaviorSanitizer (fatal), -O2 with line
#                            tables only, no benchmarks; every GoogleTest suite and the Python
#                            tests, ctest. With clang the same tree builds the libFuzzer
#                            targets too (TPGMM_FUZZ_TARGETS=ON: the fuzzer's coverage on the
#                            readers' sources and the targets only)
#   3. tsan     build-tsan/  ThreadSanitizer: test_threads (concurrent reproduction) and the studio's
#                            server (tests/studio: concurrent requests, cancel, signals)
#   4. fuzz     every libFuzzer target run 30 s, two at a time (scripts/fuzz_smoke.sh): the ones
#                            stage 2 built in build-asan/, or (run alone, or with SAN_CXX=g++)
#                            built in build-fuzz/
# Stages 2 and 3 are compiled with clang++ (it builds the sanitized tree about twice as fast as
# g++ and its UBSan checks more, e.g. float-to-int overflow); SAN_CXX=g++ uses GCC instead. Stage
# 4 always uses clang++ (libFuzzer).
# Why one ASan tree for the tests and the fuzzers: the library compiled once under ASan + UBSan
# instead of twice (the separate fuzz build took ~15 of the ~85 minutes); the coverage only where
# the fuzzers look (the readers), since coverage everywhere made the ASan tests ~2.5x slower. The
# coverage-guided campaigns of the whole project are scripts/fuzz.sh's build-fuzz/ (TPGMM_FUZZ).
# Why line tables only (-gline-tables-only, GCC -g1): a sanitizer report needs file:line in its
# stack, not variables, and the full -g cost ~16 % of the sanitized compile (stats.cpp: 36 s ->
# 30 s).
# Usage: bash scripts/test.sh
# Environment: BUILD (stage 1's directory, default build), JOBS (default: the number of cores),
#              STAGES (default "release asan tsan fuzz"), SAN_CXX (default clang++).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD=${BUILD:-build}
JOBS=${JOBS:-$(nproc)}
STAGES=${STAGES:-release asan tsan fuzz}
SAN_CXX=${SAN_CXX:-clang++}
if ! command -v "$SAN_CXX" > /dev/null; then
  echo "test.sh: $SAN_CXX not found; the sanitizer stages use g++"
  SAN_CXX=g++
fi
SAN_FUZZ=OFF
SAN_DEBUG=-g1
if "$SAN_CXX" --version | grep -q clang; then
  SAN_FUZZ=ON
  SAN_DEBUG=-gline-tables-only
fi
SAN_FLAGS="-O2 $SAN_DEBUG -DNDEBUG"
START=$(date +%s)
timings=()

run_stage() {  # name, then the commands run by the stage function
  local name=$1 t0
  t0=$(date +%s)
  echo "=== test.sh: stage $name ==="
  "stage_$name"
  timings+=("$name $(( $(date +%s) - t0 )) s")
  echo "=== test.sh: stage $name passed in $(( $(date +%s) - t0 )) s ==="
}

stage_release() {
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DTPGMM_REQUIRE_BROWSER_TESTS=ON
  cmake --build "$BUILD" -j "$JOBS"
  ctest --test-dir "$BUILD" --output-on-failure -j "$JOBS"
}

stage_asan() {
  # The Python module too: its tests run as ctest python_pytest_asan under the preloaded ASan
  # runtime (python/CMakeLists.txt).
  cmake -S . -B build-asan -G Ninja -DCMAKE_CXX_COMPILER="$SAN_CXX" -DTPGMM_SANITIZE=address,undefined \
    -DTPGMM_FUZZ_TARGETS="$SAN_FUZZ" -DTPGMM_BUILD_PYTHON=ON -DTPGMM_BUILD_BENCHMARKS=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$SAN_FLAGS" \
    -DTPGMM_REQUIRE_BROWSER_TESTS=ON
  cmake --build build-asan -j "$JOBS"
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0:strict_string_checks=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan --output-on-failure -j "$JOBS"
}

stage_tsan() {
  cmake -S . -B build-tsan -G Ninja -DCMAKE_CXX_COMPILER="$SAN_CXX" -DTPGMM_SANITIZE=thread \
    -DTPGMM_BUILD_PYTHON=OFF -DTPGMM_BUILD_BENCHMARKS=OFF -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$SAN_FLAGS" -DTPGMM_REQUIRE_BROWSER_TESTS=ON
  cmake --build build-tsan -j "$JOBS" --target test_threads tpgmm_cli
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1 build-tsan/tests/test_threads
  # The studio's server under ThreadSanitizer: its whole API test (100 concurrent reproductions,
  # a cancel during an addition, a client gone mid-addition, SIGTERM during requests) and its
  # access checks, against the TSan build of the tool. A report stops the server (exit 66), which
  # the tests see as a failed answer or a non-zero exit at SIGTERM.
  TSAN_OPTIONS=halt_on_error=1:second_deadlock_stack=1:exitcode=66 TPGMM_CLI=build-tsan/tpgmm \
    /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/studio/test_studio_api.py \
    tests/studio/test_studio_access.py
}

stage_fuzz() {
  # Every libFuzzer target (clang, ASan + UBSan) run 30 s from its seeds, so the targets keep
  # compiling and their seeds stay clean (the long runs: docs/RELIABILITY.md): stage asan's
  # targets when it built them, else a build of their own in build-fuzz/.
  if [ -x build-asan/fuzz/fuzz_demonstrations ] && [ "$SAN_FUZZ" = ON ]; then
    cmake --build build-asan -j "$JOBS"  # up to date after stage asan: a no-op check
    BUILD=build-asan NO_BUILD=1 JOBS="$JOBS" bash scripts/fuzz_smoke.sh 30
  else
    BUILD=build-fuzz JOBS="$JOBS" bash scripts/fuzz_smoke.sh 30
  fi
}

for s in $STAGES; do run_stage "$s"; done
summary=$(printf '%s, ' "${timings[@]}")
echo "test.sh: all stages passed in $(( $(date +%s) - START )) s (${summary%, })"
