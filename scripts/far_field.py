#!/usr/bin/env python3
"""How far the water far from a body stays from hydrostatic pressure, from a run's VTK frames.

    deltafish run cases/fish_near_surface.toml --headless --out RUN \
        --set output.vtk=true --set output.every=0.05 --set time.t_end=0.6
    python3 scripts/far_field.py RUN [--depth 0.74] [--rho0 1000] [--g 9.81] [--gap 0.5] \
        [--ymin 0.05] [--ymax 0.6]

For each frame: the rms and the largest |p − ρ0 g (D − y)| / (ρ0 g D) over the fluid between
ymin and ymax above the floor and more than `gap` (m) along x from every body ghost (all the
fluid if the case has no body), with D the still water's depth. Used for
docs/validation/fish.md ("Near the surface"). Standard library only.
"""
import argparse
import base64
import math
import re
import struct
import sys
from pathlib import Path


def arrays(path):
    """The named DataArrays of one deltafish .vtp file (base64 with a UInt32 byte-count header)."""
    out = {}
    text = path.read_text()
    for m in re.finditer(r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d)" format="binary">([^<]*)</DataArray>', text):
        ty, name, comps, data = m.group(1), m.group(2), int(m.group(3)), m.group(4)
        raw = base64.b64decode(data)
        n = int.from_bytes(raw[:4], "little")
        code = "d" if ty == "Float64" else "i"
        a = struct.unpack(f"<{n // struct.calcsize(code)}{code}", raw[4:4 + n])
        out[name] = [a[k:k + comps] for k in range(0, len(a), comps)] if comps > 1 else list(a)
    return out


def times(pvd):
    return [(float(t), f) for t, f in re.findall(r'timestep="([^"]+)" group="" part="0" file="([^"]+)"', pvd.read_text())]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("--depth", type=float, default=0.74, help="still water depth D (m)")
    ap.add_argument("--rho0", type=float, default=1000.0)
    ap.add_argument("--g", type=float, default=9.81)
    ap.add_argument("--gap", type=float, default=0.5, help="distance along x from any body ghost (m)")
    ap.add_argument("--ymin", type=float, default=0.05)
    ap.add_argument("--ymax", type=float, default=0.6)
    a = ap.parse_args()
    vtk = Path(a.run) / "vtk"
    frames = times(vtk / "particles.pvd")
    if not frames:
        sys.exit(f"no frames in {vtk} (run with --set output.vtk=true)")
    bodies = sorted(vtk.glob("body_*.pvd"))
    scale = a.rho0 * a.g * a.depth
    print("t [s]  rms [% of rho0 g D]  max [%]")
    for k, (t, f) in enumerate(frames):
        d = arrays(vtk / f)
        spans = []
        for b in bodies:
            bx = [q[0] for q in arrays(vtk / times(b)[k][1])["position"]]
            spans.append((min(bx) - a.gap, max(bx) + a.gap))
        e = [
            (p - a.rho0 * a.g * (a.depth - q[1])) / scale
            for q, kd, p in zip(d["position"], d["kind"], d["pressure"])
            if kd == 0 and a.ymin < q[1] < a.ymax and not any(lo < q[0] < hi for lo, hi in spans)
        ]
        rms = math.sqrt(sum(v * v for v in e) / len(e))
        print(f"{t:.3f}  {100 * rms:.2f}  {100 * max(abs(v) for v in e):.2f}")


if __name__ == "__main__":
    main()
