#!/usr/bin/env bash
# Where the thin-body cut starts moves a rigid foil's pressure force, and more at a higher sound
# speed (issue 5; docs/validation/fish.md). The fish of fish_towed.toml without its
# undulation (h_max = 0), towed at U through still water, four periods (the first ramps the
# speed up), at c0 = 10 and 20 m/s, with the cut from its automatic start, without the cut, and
# from 0.6 L and 0.8 L (bodies[].thin_body_cut_from; L/Δx 50 and 100 start it at 0.665 L and
# 0.855 L by themselves). A rigid symmetric foil at zero incidence feels a drag; neither its
# size nor its sign should depend on c0 or on where the cut starts.
# Usage: scripts/cut_study.sh [DX] [U] [TAIL]   (defaults 0.0148 = L/Δx 25, 0.6 m/s, hidden;
# TAIL is bodies[].tail_ghosts, `hidden` or `own_side`: docs/validation/fish.md); 8 runs,
# ≈ 25 min on two cores at L/Δx 25 (two runs at a time, one thread each).
# Results: out/cut_study/dx<DX>[_own_side]/<cut>_c<c0>/bodies.csv and the table printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
dx=${1:-0.0148}
u=${2:-0.6}
tail=${3:-hidden}
out=out/cut_study/dx$dx
[ "$tail" = hidden ] || out=${out}_$tail
cargo build --release -q
declare -A cut=([auto]="" [none]="--set bodies[0].thin_body_cut=false"
                [0.6]="--set bodies[0].thin_body_cut_from=0.6" [0.8]="--set bodies[0].thin_body_cut_from=0.8")
run() {  # run NAME C0 EXTRA...
  local name=$1 c=$2; shift 2
  [ -f "$out/$name/.done" ] && return
  # Without the cut there are no per-side ghosts: tail_ghosts stays at its default there.
  local tl=(--set "bodies[0].tail_ghosts=\"$tail\"")
  [[ "$*" == *thin_body_cut=false* ]] && tl=()
  RAYON_NUM_THREADS=1 ./target/release/deltafish run cases/fish_towed.toml --headless --out "$out/$name" \
    --set discretisation.dx="$dx" --set "bodies[0].velocity=[$u, 0.0]" --set bodies[0].undulation.h_max=0.0 \
    --set time.t_end=1.112 --set fluid.c0_factor="$c" "${tl[@]}" "$@" >/dev/null
  touch "$out/$name/.done"
}
for k in auto none 0.6 0.8; do
  # shellcheck disable=SC2086
  run "${k}_c10" 10 ${cut[$k]} & run "${k}_c20" 20 ${cut[$k]} & wait
done
echo "cut from   c0 (m/s)   cycle-mean fx over periods 2, 3, 4 [N/m] (pressure part)"
for k in auto none 0.6 0.8; do
  for c in 10 20; do
    row=$(python3 scripts/cycle_means.py "$out/${k}_c$c" --parts | sed -n '2,4p' \
      | sed -E 's/.*fx ([-+0-9.]+) N\/m  \(pressure ([-+0-9.]+),.*/\1 (\2)/' | paste -sd' ')
    printf '%-9s  %-9s  %s\n' "$k" "$c" "$row"
  done
done
