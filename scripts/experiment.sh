#!/usr/bin/env bash
# The paper's experiments end to end: sets up (Debian packages), builds, runs
# `tpgmm experiment NAME` (default sweeping; also grid, sleeve, distant, pbdlib or all), prints the
# table and says where the tables and figures are.
# Usage: bash scripts/experiment.sh [NAME]        (OUT=dir to choose the output directory)
set -euo pipefail
cd "$(dirname "$0")/.."
NAME=${1:-sweeping}
BUILD=${BUILD:-build}
OUT=${OUT:-out/$NAME}
bash scripts/setup.sh
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD"
echo
echo "Running: $BUILD/tpgmm experiment $NAME --out $OUT"
"$BUILD/tpgmm" experiment "$NAME" --out "$OUT"
echo
echo "Tables: $OUT/*.md, $OUT/*.csv, $OUT/*.json (per-demonstration tables in the .md files)"
if ls "$OUT"/figures/*.png > /dev/null 2>&1; then
  echo "Figures (PNG and SVG): $OUT/figures/"
  ls "$OUT"/figures/*.png | sed 's/^/  /'
else
  echo "Figures: run /usr/bin/python3 experiments/plot.py $OUT (needs python3-matplotlib)"
fi
