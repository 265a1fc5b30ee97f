#!/usr/bin/env bash
# From a folder of CSV trajectories to a skill, a reproduction in a new situation and a figure,
# with the tool alone (README "Your own data"). The CSVs are six sweeping demonstrations
# (examples/sweeping-csv: t,x,y per file; points.json: each one's object position).
# Usage: bash examples/from_csv.sh [OUT]        (TPGMM=path/to/tpgmm, default build/tpgmm)
set -euo pipefail
cd "$(dirname "$0")/.."
TPGMM=${TPGMM:-build/tpgmm}
OUT=${1:-examples/out/from_csv}
mkdir -p "$OUT"
CSV=examples/sweeping-csv

# 1. Demonstrations: the start frame from each path's first samples, the object frame at the
#    object's position (points.json), the dustpan frame from its last samples (Appendix A.1).
"$TPGMM" import "$CSV"/demo0*.csv --frame start --frame object=@ --frame end \
  --points "$CSV"/points.json -o "$OUT/demos.json"
# 2. A skill with the paper's K = 4.
"$TPGMM" fit "$OUT/demos.json" -k 4 -o "$OUT/skill.json"
# 3. A new situation, written from points: where the robot starts (facing along its first
#    motion), where the object is, where the dustpan is (facing back along the last motion).
"$TPGMM" import --situations --t 0.01:2:200 --name new \
  --frame start=-0.9,-0.35:towards=-0.8,-0.28 --frame object=0.0,0.45 \
  --frame dustpan=0.85,-0.25:towards=0.75,-0.21 -o "$OUT/new.json"
# 4. The reproduction (mean and GMR covariance) for it, and a figure of the skill in it.
"$TPGMM" reproduce "$OUT/skill.json" "$OUT/new.json" --smooth 2 -o "$OUT/new_trajectory.json"
"$TPGMM" plot "$OUT/skill.json" "$OUT/new.json" -o "$OUT/skill.png"
"$TPGMM" info "$OUT/skill.json"
