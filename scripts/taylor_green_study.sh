#!/usr/bin/env bash
# The Taylor–Green studies whose results are recorded in README.md: convergence in nx,
# perfect lattice with and without shifting, RK4 against RK2 (error and wall time), and the
# largest stable CFL. Usage: scripts/taylor_green_study.sh [OUTDIR]   (takes ~15 min on 1 core)
set -u
out=${1:-out/study}
mkdir -p "$out"
bin=${DELTAFISH:-target/release/deltafish}
row() { # name, then --set args
  local name=$1; shift
  local sets=(); for s in "$@"; do sets+=(--set "$s"); done
  local t0=$(date +%s.%N)
  "$bin" run cases/taylor_green.toml --headless --out "$out/$name" "${sets[@]}" >/dev/null 2>"$out/$name.log"
  local rc=$? t1=$(date +%s.%N)
  local last=$(tail -1 "$out/$name/series.csv" 2>/dev/null)
  python3 - "$name" "$rc" "$t0" "$t1" "$last" <<'PY'
import sys
name, rc, t0, t1, last = sys.argv[1:]
v = last.split(",")
try:
    t, linf, l1, pl1, ke = float(v[0]), float(v[8]), float(v[9]), float(v[10]), float(v[11])
    print(f"{name:28s} exit={rc} t={t:.3f} linf={100*linf:.2f}% l1={100*l1:.2f}% p_l1={100*pl1:.2f}% KE/KE_exact={ke:.4f} wall={float(t1)-float(t0):.1f}s")
except Exception:
    print(f"{name:28s} exit={rc} (no final row)")
PY
}
{
row nx25 discretisation.dx=0.04
row nx50 discretisation.dx=0.02
row nx100 discretisation.dx=0.01
row nx50_antuono scheme.diffusion=\"antuono2010\"
row nx100_antuono discretisation.dx=0.01 scheme.diffusion=\"antuono2010\"
row nx50_noshift scheme.shifting=\"none\"
row lattice_nx50_sun2017 initial.perturb=0
row lattice_nx50_none initial.perturb=0 scheme.shifting=\"none\"
row rk4_cfl0.5 time.cfl=0.5
row rk4_cfl1 time.cfl=1.0
row rk4_cfl2 time.cfl=2.0
row rk4_cfl2.5 time.cfl=2.5
row rk4_cfl3 time.cfl=3.0
row rk2_cfl0.25 time.integrator=\"rk2\" time.cfl=0.25
row rk2_cfl0.5 time.integrator=\"rk2\" time.cfl=0.5
row rk2_cfl1 time.integrator=\"rk2\" time.cfl=1.0
row rk2_cfl1.5 time.integrator=\"rk2\" time.cfl=1.5
} | tee "$out/summary.txt"
