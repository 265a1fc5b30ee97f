#!/usr/bin/env bash
# CI smoke of the fuzz targets: builds every libFuzzer target (clang, ASan + UBSan, one build
# directory: only the targets and what they link, not the tests, the benchmarks or the Python
# module) and runs each for SECONDS (default 30) from its seeds (fuzz/seeds/TARGET) in a scratch
# corpus, so that the committed seeds are not touched. Exit 1 when any target reports a finding
# (crash, leak, sanitizer report, timeout, out of memory: libFuzzer's non-zero exit) or fails to
# build; the findings are in $BUILD/artifacts/TARGET/.
#
# Usage: bash scripts/fuzz_smoke.sh [SECONDS]
# Environment: BUILD (default build-fuzz), JOBS (build jobs, default 2).
# Cost on 2 cores: the build (~10 min from scratch, seconds when up to date) plus 8 x SECONDS.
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

failed=()
first=1
for t in "${TARGETS[@]}"; do
  log="$scratch/$t.log"
  # The first run configures and builds every target at once; the others only run.
  if [ "$first" = 1 ]; then build=(BUILD_TARGETS="${all[*]}"); else build=(NO_BUILD=1); fi
  first=0
  if env "${build[@]}" CORPUS="$scratch/corpus-$t" SEEDS_ONLY=1 \
       bash scripts/fuzz.sh "$t" "$SECONDS_EACH" > "$log" 2>&1; then
    echo "fuzz_smoke: fuzz_$t clean for $SECONDS_EACH s: $(grep -E '^Done [0-9]+ runs' "$log" | tail -1)"
  else
    echo "fuzz_smoke: fuzz_$t FAILED (log below; findings in $BUILD/artifacts/$t/)"
    tail -n 60 "$log"
    failed+=("$t")
    # A failed build leaves nothing to run.
    [ -x "$BUILD/fuzz/fuzz_$t" ] || break
  fi
done
if [ ${#failed[@]} -ne 0 ]; then
  echo "fuzz_smoke: findings or failures in: ${failed[*]}" >&2
  exit 1
fi
echo "fuzz_smoke: all ${#TARGETS[@]} targets clean for $SECONDS_EACH s each"
