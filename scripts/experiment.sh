#!/usr/bin/env bash
# The paper's experiments end to end: sets up (Debian packages), builds only what the experiments
# need (the `tpgmm` tool; the figures are drawn by experiments/plot.py with Debian's matplotlib),
# runs `tpgmm experiment NAME` (default sweeping; also grid, sleeve, distant, pbdlib or all), prints
# the tables and says where the tables and figures are, and how long each part took.
# Usage: bash scripts/experiment.sh [NAME]        (OUT=dir to choose the output directory)
# Environment: BUILD (default build), JOBS (build jobs, default: the number of cores).
set -euo pipefail
cd "$(dirname "$0")/.."
NAME=${1:-sweeping}
BUILD=${BUILD:-build}
OUT=${OUT:-out/$NAME}
JOBS=${JOBS:-$(nproc)}
t0=$(date +%s)
bash scripts/setup.sh
t1=$(date +%s)
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release > "$BUILD.configure.log" 2>&1 ||
  { cat "$BUILD.configure.log"; exit 1; }
cmake --build "$BUILD" -j "$JOBS" --target tpgmm_cli
t2=$(date +%s)
echo
echo "Running: $BUILD/tpgmm experiment $NAME --out $OUT"
"$BUILD/tpgmm" experiment "$NAME" --out "$OUT"
t3=$(date +%s)
echo
echo "Tables: $OUT/*.md, $OUT/*.csv, $OUT/*.json (per-demonstration tables in the .md files)"
if ls "$OUT"/figures/*.png > /dev/null 2>&1; then
  echo "Figures (PNG and SVG): $OUT/figures/"
  ls "$OUT"/figures/*.png | sed 's/^/  /'
fi
echo "Time: set-up $((t1 - t0)) s, build $((t2 - t1)) s, experiments and figures $((t3 - t2)) s," \
     "total $((t3 - t0)) s"
