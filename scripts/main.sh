#!/usr/bin/env bash
# The main job: sets up, builds, and runs every experiment of the paper (sweeping, grid, sleeve,
# distant task parameters, and the real pbdlib demonstrations) end to end, printing the tables and
# where the figures are (about 20 s of experiments and plots on this machine).
# Usage: bash scripts/main.sh            (OUT=dir to choose the output directory, default out/all)
set -euo pipefail
cd "$(dirname "$0")/.."
exec bash scripts/experiment.sh all
