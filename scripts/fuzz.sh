#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined) in build-fuzz and runs
# one of them for a bounded time on one core.
#
# Usage: bash scripts/fuzz.sh TARGET SECONDS
#   TARGET: demonstrations (tpgmm::parse_demonstrations), skill (tpgmm::parse_skill), cli (the
#           tool's argument handling, in process), csv (tpgmm::parse_csv), npy (parse_npy), npz
#           (parse_npz), frames (parse_frame_spec and parse_points, and the frames they build) or
#           studio (the studio's request handlers, studio::Api::handle); SECONDS: how long to
#           fuzz (libFuzzer -max_total_time).
# Environment: BUILD (default build-fuzz), JOBS (build jobs, default 1), FUZZ_ARGS (more libFuzzer
# options, e.g. "-seed=1 -runs=100000"), NO_BUILD=1 (use the targets already built),
# BUILD_TARGETS (what to build instead of fuzz_TARGET, e.g. every target at once), CORPUS (the
# working corpus instead of $BUILD/corpus/TARGET), SEEDS_ONLY=1 (only fuzz/seeds/TARGET, not the
# shared data). scripts/fuzz_smoke.sh (CI) uses the last four.
#
# The working corpus is $BUILD/corpus/TARGET: it starts from fuzz/seeds/TARGET (small files derived
# from the tests), plus for the readers the shipped data (data/*/demos.json, and skills
# fitted from them by the tool), and keeps what libFuzzer adds across runs. Findings (crash-*,
# leak-*, timeout-*, oom-*) go to $BUILD/artifacts/TARGET/; reproduce one with
#   $BUILD/fuzz/fuzz_TARGET $BUILD/artifacts/TARGET/crash-...
# The exit status is libFuzzer's: 0 when nothing was found.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ne 2 ]; then
  echo "usage: bash scripts/fuzz.sh demonstrations|skill|cli|csv|npy|npz|frames|studio SECONDS" >&2
  exit 2
fi
TARGET=$1
DURATION=$2
case "$TARGET" in
  demonstrations|skill|cli|csv|npy|npz|frames|studio) ;;
  *) echo "fuzz.sh: unknown target '$TARGET' (expected demonstrations, skill, cli, csv, npy, npz," \
          "frames or studio)" >&2; exit 2 ;;
esac
BUILD=${BUILD:-build-fuzz}
JOBS=${JOBS:-1}
DATA=${TPGMM_DATA:-data}

if [ "${NO_BUILD:-0}" != 1 ]; then
  bash scripts/setup.sh
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DTPGMM_FUZZ=ON \
    -DTPGMM_BUILD_TESTS=OFF -DTPGMM_BUILD_PYTHON=OFF -DTPGMM_BUILD_BENCHMARKS=OFF \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo > "$BUILD.configure.log" 2>&1 || { cat "$BUILD.configure.log"; exit 1; }
  targets=("fuzz_$TARGET")
  [ "$TARGET" = skill ] && targets+=(tpgmm_cli)
  # shellcheck disable=SC2206
  [ -n "${BUILD_TARGETS:-}" ] && targets=($BUILD_TARGETS)
  cmake --build "$BUILD" -j "$JOBS" --target "${targets[@]}"
fi

CORPUS=${CORPUS:-$BUILD/corpus/$TARGET}
mkdir -p "$CORPUS" "$BUILD/artifacts/$TARGET"
corpus=$(cd "$CORPUS" && pwd)        # absolute: the cli target changes directory
artifacts=$(cd "$BUILD/artifacts/$TARGET" && pwd)
cp -n fuzz/seeds/"$TARGET"/* "$corpus"/ 2>/dev/null || true
if [ -d "$DATA" ] && [ "${SEEDS_ONLY:-0}" != 1 ]; then
  case "$TARGET" in
    demonstrations)
      for f in "$DATA"/*/demos.json; do cp -n "$f" "$corpus/shared-$(basename "$(dirname "$f")").json"; done ;;
    skill)
      # Skills as `tpgmm fit` and `tpgmm add` write them, from the shared demonstrations.
      for f in "$DATA"/*/demos.json; do
        n=$(basename "$(dirname "$f")")
        [ -e "$corpus/shared-$n-k3.json" ] || "$BUILD/tpgmm" fit "$f" -k 3 -o "$corpus/shared-$n-k3.json" -q
      done ;;
  esac
fi

options=(-max_total_time="$DURATION" -timeout=25 -rss_limit_mb=2048 -print_final_stats=1
         -artifact_prefix="$artifacts/")
# -max_len: above the largest seed (fuzz/seeds/TARGET), so that none is cut.
case "$TARGET" in
  demonstrations|skill) options+=(-dict="$PWD/fuzz/json.dict") ;;
  cli) options+=(-close_fd_mask=3 -max_len=512) ;;  # the tool's own output is not needed
  csv|npy|npz) options+=(-dict="$PWD/fuzz/import.dict" -max_len=8192) ;;
  frames) options+=(-dict="$PWD/fuzz/import.dict" -max_len=1024) ;;
  studio) options+=(-dict="$PWD/fuzz/json.dict" -max_len=32768) ;;
esac
echo "fuzz.sh: fuzz_$TARGET for $DURATION s, corpus $corpus ($(ls "$corpus" | wc -l) files), findings in $artifacts/"
# shellcheck disable=SC2086
exec "$PWD/$BUILD/fuzz/fuzz_$TARGET" "${options[@]}" ${FUZZ_ARGS:-} "$corpus"
