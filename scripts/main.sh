#!/usr/bin/env bash
# The main job: sets up, builds the tool, learns a skill from the real pbdlib demonstrations and
# prints the table of eq. 17 errors. Usage: bash scripts/main.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD=${BUILD:-build}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$BUILD" -j "$(nproc)" --target tpgmm_cli
DATA=$(cd .. && pwd)/shared/data/pbdlib-tpgmm01
OUT=${OUT:-out/main}
mkdir -p "$OUT"
"$BUILD/tpgmm" fit "$DATA/demos.json" -k 3 -o "$OUT/skill.json"
echo
echo "Eq. 17 error (mean Euclidean distance) of each demonstration's reproduction:"
"$BUILD/tpgmm" evaluate "$OUT/skill.json" "$DATA/demos.json" --format table
echo
echo "skill written to $OUT/skill.json"
