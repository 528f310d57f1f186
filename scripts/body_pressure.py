#!/usr/bin/env python3
"""Pressure of the fluid beside a body, by region of its material coordinate s, from a run's
VTK output (`--set output.vtk=true`; needs numpy; reads the files with wake_mean.py's reader).

usage: body_pressure.py RUN DX [T0 T1] [--body NAME] [--length L]
For each output frame with T0 < t <= T1 (default 0.556–1.39 s: periods 3–5 of T = 0.278 s), the
fluid particles within 1.5 DX of the body's ghosts of s/L in [0.9, tail], [0.75, 0.9) and
[0.4, 0.6); prints over the frames the mean pressure (Pa), the mean of each frame's minimum, the
lowest, the mean 5th percentile and the mean number of particles. docs/validation/fish.md: the
suction at the tail tip grows like c0.
"""
import argparse
import os

import numpy as np

from wake_mean import frames, read_vtp

ap = argparse.ArgumentParser()
ap.add_argument("run"); ap.add_argument("dx", type=float)
ap.add_argument("t0", type=float, nargs="?", default=0.556); ap.add_argument("t1", type=float, nargs="?", default=1.39)
ap.add_argument("--body", default="fish"); ap.add_argument("--length", type=float, default=0.37)
a_ = ap.parse_args()
run, dx, t0, t1, L = a_.run, a_.dx, a_.t0, a_.t1, a_.length
regions = {"0.9L-tail": (0.9, 1.01), "0.75-0.9L": (0.75, 0.9), "0.4-0.6L": (0.4, 0.6)}
acc = {k: [] for k in regions}
for t, path in sorted(frames(os.path.join(run, "vtk"))):
    if not (t0 < t <= t1): continue
    a = read_vtp(path)
    fl = a["kind"] == 0  # fluid
    xf, pf = a["position"][fl][:, :2], a["pressure"][fl]
    b = read_vtp(path.replace("particles_", f"body_{a_.body}_"))
    xb, s = b["position"][:, :2], b["material_s"] / L
    for k, (lo, hi) in regions.items():
        g = xb[(s >= lo) & (s < hi)]
        # the fluid within 1.5 dx of a ghost of the region
        lo_, hi_ = g.min(0) - 2 * dx, g.max(0) + 2 * dx
        cand = np.where(np.all((xf > lo_) & (xf < hi_), axis=1))[0]
        if len(cand) == 0: continue
        d2 = ((xf[cand, None, :] - g[None, :, :]) ** 2).sum(-1).min(1)
        sel = cand[d2 < (1.5 * dx) ** 2]
        p = pf[sel]
        acc[k].append((p.mean(), p.min(), np.percentile(p, 5), len(sel)))
for k, v in acc.items():
    v = np.array(v)
    print(f"{run} {k}: frames {len(v)}, mean p {v[:,0].mean():8.1f} Pa, mean of min {v[:,1].mean():8.1f}, min {v[:,1].min():8.1f}, mean 5th pct {v[:,2].mean():8.1f}, n {v[:,3].mean():.0f}")
