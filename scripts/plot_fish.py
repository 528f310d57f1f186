#!/usr/bin/env python3
"""The fish figures of docs/validation/fish.md (matplotlib).

usage: plot_fish.py speed OUT.png LABEL=RUN_DIR ...        surge speed against t/T
       plot_fish.py sweep OUT.png LABEL:FREE_U:U=RUN_DIR,U=RUN_DIR ...  towed thrust against U
Runs are deltafish output directories with bodies.csv; cycle means over each period T = 0.278 s.
"""
import csv, os, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

T = 0.278

def load(d, q):
    rows = list(csv.reader(open(os.path.join(d, "bodies.csv"))))
    names = [c.split(" [")[0] for c in rows[0]]
    data = [list(map(float, r)) for r in rows[1:] if r]
    body = names[3].split(".")[1]
    it, idt, ic = names.index("t"), names.index("dt"), names.index(f"body.{body}.{q}")
    return [r[it] for r in data], [r[ic] for r in data], [r[idt] for r in data]

def cycle_means(t, v, dt, last=3):
    n = int(t[-1] / T + 1e-6)
    out = []
    for k in range(n):
        sel = [(vi, di) for ti, vi, di in zip(t, v, dt) if k * T < ti <= (k + 1) * T + 1e-9]
        out.append(sum(a * b for a, b in sel) / sum(b for _, b in sel))
    return out

mode, png = sys.argv[1], sys.argv[2]
fig, ax = plt.subplots(figsize=(7, 4))
if mode == "speed":
    for arg in sys.argv[3:]:
        label, d = arg.rsplit("=", 1)
        t, v, dt = load(d, "vx")
        line, = ax.plot([x / T for x in t], v, lw=0.6, alpha=0.5)
        m = cycle_means(t, v, dt)
        ax.plot([k + 0.5 for k in range(len(m))], m, "o-", color=line.get_color(), label=f"{label}: cycle means")
    ax.set_xlabel("t / T")
    ax.set_ylabel("surge speed U (m/s)")
    ax.set_title("Self-propelled NACA0012 fish from rest (fish.toml)")
else:
    for k, group in enumerate(sys.argv[3:]):
        label, free_u, runs = group.split(":", 2)
        us, fs = [], []
        for run in runs.split(","):
            u, d = run.split("=", 1)
            t, f, dt = load(d, "fx")
            us.append(float(u))
            fs.append(sum(cycle_means(t, f, dt)[-3:]) / 3)
        c = f"C{k}"
        ax.plot(us, fs, "o-", color=c, label=f"{label}: towed, mean fx over the last 3 of 8 periods")
        ax.axvline(float(free_u), color=c, ls="--", label=f"{label}: free speed, last 3 periods {float(free_u):.3f} m/s")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("towing speed U (m/s)")
    ax.set_ylabel("cycle-mean force on the fish fx (N/m)")
    ax.set_title("Approach 1 (towed) against Approach 2 (free)")
ax.grid(alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(png, dpi=110)
print("wrote", png)
