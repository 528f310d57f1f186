#!/usr/bin/env bash
# The fish's cruising speed: fish.toml in a tank 12 L long (the 8 L tank of the live case moves
# the speed at t = 10T by ≈ 5 %: docs/validation/fish.md), PERIODS tail-beat periods, a checkpoint
# every period; then the cycle means and the period from which the speed stays within ±1 %.
# Run again after an interruption and it resumes from the newest checkpoint (bit for bit).
# Usage: scripts/cruise.sh [DX] [PERIODS] [SEED]   (defaults 0.0074 = L/Δx 50, 16, 1)
# Measured (16 periods): L/Δx 25 (0.0148) 3.8 min on one thread beside another run; 50 (0.0074)
# 16.5 min alone on two cores; 100 (0.0037) ≈ 11 min per period on two cores, ≈ 3 h.
# Results: out/cruise/dx<DX>/bodies.csv (a finished run is only summarised again).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/resumable.sh
dx=${1:-0.0074}
periods=${2:-16}
seed=${3:-1}
out=out/cruise/dx$dx
t_end=$(python3 -c "print(round($periods * 0.278, 6))")
cargo build --release -q
sets=(--set discretisation.dx="$dx" --set 'domain.max=[4.44, 1.48]' --set time.t_end="$t_end"
      --set initial.seed="$seed" --set output.checkpoint_every=0.278)
resumable_run "$out" cases/fish.toml "${sets[@]}"
python3 scripts/cycle_means.py "$out" --settle 0.01
