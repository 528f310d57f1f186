#!/usr/bin/env bash
# The two approaches agree (issue 5): tow the fish at a few speeds (Approach 1) and find where
# the cycle-mean force over the last three of eight periods crosses zero; compare with the free
# cruising speed of fish.toml (Approach 2). Usage: scripts/towed_sweep.sh [DX] [U ...]
# Results: out/towed_sweep/<U>/bodies.csv and the table printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
dx=${1:-0.0148}; shift || true
speeds=${*:-0.4 0.5 0.6}
cargo build --release -q
for u in $speeds; do
  ./target/release/deltafish run cases/fish_towed.toml --headless --out "out/towed_sweep/dx$dx/$u" \
    --set discretisation.dx="$dx" --set "bodies[0].velocity=[$u, 0.0]" >/dev/null
done
echo "U [m/s]   mean fx over the last 3 periods [N/m]"
for u in $speeds; do
  printf '%s   %s\n' "$u" "$(python3 scripts/cycle_means.py "out/towed_sweep/dx$dx/$u" | tail -1)"
done
