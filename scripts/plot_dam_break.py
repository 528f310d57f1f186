#!/usr/bin/env python3
"""The dam-break figures of docs/validation/dam_break.md: surge front against Koshizuka & Oka / Martin & Moyce, and
P1 against Buchner's first peak.
usage: plot_dam_break.py COLUMN_RUN_DIR [TANK_RUN_DIR [COLUMN_2X_DIR TANK_2X_DIR]]
(the optional pair: the same cases at twice the resolution, drawn beside the default)."""
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

def series(d):
    with open(f"{d}/series.csv") as f:
        r = csv.reader(f)
        head = [h.split(" [")[0] for h in next(r)]
        rows = [[float(v) for v in row] for row in r if row]
    return {h: [row[k] for row in rows] for k, h in enumerate(head)}

def curve(path):
    pts = []
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#")]
    head = lines[0].strip().split(",")
    it, ix = head.index("t_star"), head.index("x_star")
    for l in lines[1:]:
        v = l.strip().split(",")
        pts.append((float(v[it]), float(v[ix])))
    return pts

g, L = 9.81, 0.146
s = series(sys.argv[1])
fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=110)
ts = (2 * g / L) ** 0.5
ax.plot([t * ts for t in s["t"]], [x / L for x in s["front_x"]], label="deltafish (L/Δx = 40)")
if len(sys.argv) > 4:
    s2 = series(sys.argv[3])
    ax.plot([t * ts for t in s2["t"]], [x / L for x in s2["front_x"]], "--", label="deltafish (L/Δx = 80)")
ko = curve("assets/reference/dam_break_front_koshizuka_oka_1996.csv")
mm = curve("assets/reference/dam_break_front_martin_moyce_1952.csv")
ax.plot(*zip(*ko), "o", label="Koshizuka & Oka 1996")
ax.plot(*zip(*mm), "s", mfc="none", label="Martin & Moyce 1952")
ax.set_xlim(0, 3.3); ax.set_ylim(0.9, 4.2)
ax.set_xlabel("t √(2g/L)"); ax.set_ylabel("z / L"); ax.grid(alpha=0.3); ax.legend()
ax.set_title("Dam break, column 2L × L: surge front")
fig.tight_layout(); fig.savefig("assets/dam_break_front.png")

if len(sys.argv) > 2:
    H = 0.6
    s = series(sys.argv[2])
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=110)
    ax.plot([t * (g / H) ** 0.5 for t in s["t"]], [p / (1000 * g * H) for p in s["p1"]], lw=0.8, label="deltafish P1 (H/Δx = 50)")
    if len(sys.argv) > 4:
        s2 = series(sys.argv[4])
        ax.plot([t * (g / H) ** 0.5 for t in s2["t"]], [p / (1000 * g * H) for p in s2["p1"]], lw=0.8, alpha=0.8, label="deltafish P1 (H/Δx = 100)")
    ax.plot([2.77], [0.69], "k*", ms=12, label="Buchner 2002: first peak")
    ax.axhspan(0.54, 0.54, color="k", lw=0.5)
    ax.set_xlabel("t √(g/H)"); ax.set_ylabel("p / (ρ0 g H)"); ax.set_xlim(0, 8); ax.set_ylim(-1, 3)
    ax.grid(alpha=0.3); ax.legend(); ax.set_title("Dam break (Colagrossi & Landrini tank): pressure at P1")
    fig.tight_layout(); fig.savefig("assets/dam_break_p1.png")
