#!/usr/bin/env bash
# CI smoke of the fuzz targets: builds every libFuzzer target (clang, ASan + UBSan, one build
# directory: only the targets and what they link, not the tests, the benchmarks or the Python
# module) and runs each for SECONDS (default 30) from its seeds (fuzz/seeds/TARGET) in a scratch
# corpus, so that the committed seeds are not touched; JOBS targets at a time (each fuzzer runs on
# one core). Exit 1 when any target reports a finding (crash, leak, sanitizer report, timeout, out
# of memory: libFuzzer's non-zero exit) or fails to build; the findings are in
# $BUILD/artifacts/TARGET/.
#
# Usage: bash scripts/fuzz_smoke.sh [SECONDS]
# Environment: BUILD (default build-fuzz), JOBS (build jobs and fuzzers at a time, default 2),
#              NO_BUILD=1 (run the targets already built in $BUILD, e.g. scripts/test.sh's ASan
#              tree configured with TPGMM_FUZZ_TARGETS=ON, without configuring or building).
# Cost on 2 cores: the build (~10 min from scratch, seconds when up to date) plus 8 x SECONDS / 2.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_EACH=${1:-30}
export BUILD=${BUILD:-build-fuzz}
export JOBS=${JOBS:-2}
TARGETS=(demonstrations skill cli csv npy npz frames studio)

all=()
for t in "${TARGETS[@]}"; do all+=("fuzz_$t"); done
scratch=$(mktemp -d "${TMPDIR:-/tmp}/tpgmm-fuzz-smoke.XXXXXX")
trap 'rm -rf "$scratch"' EXIT

if [ "${NO_BUILD:-0}" != 1 ]; then
  # Configures and builds every target at once (fuzz.sh's build, with a zero-second run).
  if ! BUILD_TARGETS="${all[*]}" CORPUS="$scratch/corpus-build" SEEDS_ONLY=1 \
       bash scripts/fuzz.sh demonstrations 1 > "$scratch/build.log" 2>&1; then
    echo "fuzz_smoke: the build of the fuzz targets FAILED (log below)"
    tail -n 60 "$scratch/build.log"
    exit 1
  fi
fi
for t in "${all[@]}"; do
  if [ ! -x "$BUILD/fuzz/$t" ]; then
    echo "fuzz_smoke: $BUILD/fuzz/$t was not built" >&2
    exit 1
  fi
done

run_one() {  # target: its log in $scratch/TARGET.log, its exit status in $scratch/TARGET.rc
  local t=$1 rc=0
  NO_BUILD=1 CORPUS="$scratch/corpus-$t" SEEDS_ONLY=1 \
    bash scripts/fuzz.sh "$t" "$SECONDS_EACH" > "$scratch/$t.log" 2>&1 || rc=$?
  echo "$rc" > "$scratch/$t.rc"
}
running=0
for t in "${TARGETS[@]}"; do
  if [ "$running" -ge "$JOBS" ]; then wait -n || true; running=$((running - 1)); fi
  run_one "$t" &
  running=$((running + 1))
done
wait

failed=()
for t in "${TARGETS[@]}"; do
  log="$scratch/$t.log"
  if [ "$(cat "$scratch/$t.rc" 2>/dev/null || echo 1)" = 0 ]; then
    echo "fuzz_smoke: fuzz_$t clean for $SECONDS_EACH s: $(grep -E '^Done [0-9]+ runs' "$log" | tail -1)"
  else
    echo "fuzz_smoke: fuzz_$t FAILED (log below; findings in $BUILD/artifacts/$t/)"
    tail -n 60 "$log"
    failed+=("$t")
  fi
done
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz_smoke: findings or failures in: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz_smoke: all ${#TARGETS[@]} targets clean for $SECONDS_EACH s each"
