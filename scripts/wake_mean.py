"""Period-averaged wake of a self-propelled fish, from a run's ParaView output (run with
`--set output.vtk=true`). Usage:

    python3 scripts/wake_mean.py RUN_DIR [--periods 2] [--period 0.278] [--body fish] [--length 0.37]

Over the last `periods` tail-beat periods it takes, at each frame, the fluid particles in a box
that follows the tail (x from 0.2 L to 1.5 L behind it, |y − y_head| < 0.5 L; heading 0, the
fish swimming towards +x) and averages, in the lab frame:
- u_x along the centreline band |y − y_head| < 0.1 L: negative = a jet thrown back from the
  swimmer (a reverse Kármán street, thrust wake), positive = fluid dragged along (a drag wake);
- the u_x profile across the wake, in bins of 0.05 L;
- the vorticity above and below the centreline (|Δy| < 0.3 L): a reverse Kármán street has
  clockwise (negative) vortices above and counter-clockwise (positive) ones below, which induce
  the backward jet between the rows.
Needs only numpy (reads VTK's inline binary format itself).
"""
import argparse
import base64
import csv
import os
import xml.etree.ElementTree as ET

import numpy as np

TYPES = {"Float64": "<f8", "Int32": "<i4", "UInt32": "<u4"}


def read_vtp(path):
    root = ET.parse(path).getroot()
    arrays = {}
    for da in root.iter("DataArray"):
        raw = base64.b64decode(da.text.strip())
        v = np.frombuffer(raw[4:], dtype=TYPES[da.get("type")])
        c = int(da.get("NumberOfComponents", "1"))
        arrays[da.get("Name")] = v.reshape(-1, c) if c > 1 else v
    return arrays


def frames(vtk_dir):
    root = ET.parse(os.path.join(vtk_dir, "particles.pvd")).getroot()
    return [(float(d.get("timestep")), os.path.join(vtk_dir, d.get("file"))) for d in root.iter("DataSet")]


def body_track(run_dir, body):
    with open(os.path.join(run_dir, "bodies.csv")) as f:
        rows = list(csv.reader(f))
    head = [h.split()[0] for h in rows[0]]
    ix, iy = head.index(f"body.{body}.x"), head.index(f"body.{body}.y")
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return data[:, 0], data[:, ix], data[:, iy]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--periods", type=float, default=2.0)
    ap.add_argument("--period", type=float, default=0.278)
    ap.add_argument("--body", default="fish")
    ap.add_argument("--length", type=float, default=0.37)
    a = ap.parse_args()
    L = a.length
    fr = frames(os.path.join(a.run_dir, "vtk"))
    t_end = fr[-1][0]
    fr = [f for f in fr if f[0] > t_end - a.periods * a.period + 1e-9]
    tb, xb, yb = body_track(a.run_dir, a.body)
    bins = np.arange(-0.5, 0.5 + 1e-9, 0.05)
    prof_sum = np.zeros(len(bins) - 1)
    prof_n = np.zeros(len(bins) - 1)
    centre, upper, lower = [], [], []
    for t, path in fr:
        k = int(np.argmin(abs(tb - t)))
        xh, yh = xb[k], yb[k]
        tail = xh - L
        d = read_vtp(path)
        fl = d["kind"] == 0
        x, u, w = d["position"][fl], d["velocity"][fl], d["vorticity"][fl]
        dx = (tail - x[:, 0]) / L
        dy = (x[:, 1] - yh) / L
        box = (dx > 0.2) & (dx < 1.5) & (abs(dy) < 0.5)
        c = box & (abs(dy) < 0.1)
        centre.append(u[c, 0].mean())
        upper.append(w[box & (dy > 0) & (dy < 0.3)].mean())
        lower.append(w[box & (dy < 0) & (dy > -0.3)].mean())
        idx = np.digitize(dy[box], bins) - 1
        ok = (idx >= 0) & (idx < len(prof_sum))
        np.add.at(prof_sum, idx[ok], u[box, 0][ok])
        np.add.at(prof_n, idx[ok], 1)
    print(f"{len(fr)} frames, t = {fr[0][0]:.4f} … {fr[-1][0]:.4f} s; box 0.2–1.5 L behind the tail")
    print(f"centreline (|dy| < 0.1 L) mean u_x = {np.mean(centre):+.4f} m/s "
          f"(frame means {min(centre):+.4f} … {max(centre):+.4f}); negative = jet thrown back")
    print(f"mean vorticity 0 < dy < 0.3 L: {np.mean(upper):+.3f} 1/s, -0.3 L < dy < 0: {np.mean(lower):+.3f} 1/s "
          "(reverse Kármán: upper < 0 < lower)")
    print("u_x profile across the wake (dy/L: m/s):")
    for k in range(len(prof_sum)):
        if prof_n[k]:
            print(f"  {0.5 * (bins[k] + bins[k + 1]):+.3f}: {prof_sum[k] / prof_n[k]:+.4f}")


if __name__ == "__main__":
    main()
