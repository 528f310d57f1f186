#!/usr/bin/env python3
"""The dam break's far-wall sensors dc_p1 … dc_p4 against TrixiParticles.jl's WCSPH and De Courcy
et al.'s δ-SPH, both at H/Δx 400 (assets/reference/), in p/(ρ0 g H) against t√(g/H); and the mean
|difference| over t√(g/H) in [2.8, 6.0] that `deltafish check cases/dam_break.toml` reports.

usage: plot_sensors.py RUN_DIR [RUN_DIR ...] [--plot FILE.png]   (matplotlib for --plot)
Each RUN_DIR is a run of cases/dam_break.toml (its series.csv); the label is the directory's name.
Then, over the 0.5-wide windows of t√(g/H) in [3, 6], each sensor's mean and standard deviation
in every run and in TrixiParticles' curve (the ringing criterion of docs/validation/dam_break.md),
and the largest difference of window means between the first run and each other.
"""
import csv, math, os, sys

H, G, RHO0 = 0.6, 9.81, 1000.0
TS, PS = math.sqrt(G / H), RHO0 * G * H
REF = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "reference")
WINDOW = (2.8, 6.0)

def table(path):
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#") and l.strip()]
    head = [h.strip().split(" [")[0] for h in lines[0].split(",")]
    return head, [[float(v) for v in l.split(",")] for l in lines[1:]]

def curve(pts):
    """Sorted, repeated times averaged (as deltafish's check reads it)."""
    pts.sort()
    out = []
    for t, y in pts:
        if out and out[-1][0] == t:
            out[-1][1] += y; out[-1][2] += 1
        else:
            out.append([t, y, 1])
    return [(t, y / n) for t, y, n in out]

def at(c, t):
    for k in range(1, len(c)):
        if c[k][0] >= t:
            (t0, y0), (t1, y1) = c[k - 1], c[k]
            return y0 + (t - t0) / (t1 - t0) * (y1 - y0)
    return None

def references():
    h, rows = table(os.path.join(REF, "dam_break_trixiparticles_wcsph_h400.csv"))
    trixi = {k: curve([(r[0] * TS, r[h.index(f"P{k}_Pa")] / PS) for r in rows]) for k in range(1, 5)}
    dc = {}
    for k in range(1, 5):
        h, rows = table(os.path.join(REF, f"dam_break_pressure_decourcy_2024_P{k}.csv"))
        dc[k] = curve([(r[0], r[1]) for r in rows])
    return trixi, dc

def run(d):
    h, rows = table(os.path.join(d, "series.csv"))
    return {k: [(r[0] * TS, r[h.index(f"dc_p{k}")] / PS) for r in rows] for k in range(1, 5)}

def mean_abs(model, ref):
    diffs = [abs(y - at(ref, t)) for t, y in model if WINDOW[0] <= t <= WINDOW[1]]
    return sum(diffs) / len(diffs)

WINDOWS = [(3.0 + 0.5 * k, 3.5 + 0.5 * k) for k in range(6)]

def stats(c, a, b):
    """Mean and standard deviation of a curve's samples with t in [a, b)."""
    ys = [y for t, y in c if a <= t < b]
    m = sum(ys) / len(ys)
    return m, math.sqrt(sum((y - m) ** 2 for y in ys) / len(ys))

def windows(runs, trixi):
    print(f"\n{'run':<20} {'sensor':<7} " + " ".join(f"{a:.1f}-{b:.1f} mean/std".rjust(18) for a, b in WINDOWS))
    for name, c in [("TrixiParticles", trixi)] + runs:
        for k in range(1, 5):
            cells = [stats(c[k], a, b) for a, b in WINDOWS]
            print(f"{name:<20} dc_p{k:<3} " + " ".join(f"{m:>11.3f}/{sd:.3f}" for m, sd in cells))
    for name, c in runs:
        ratio = max(stats(c[k], a, b)[1] / stats(trixi[k], a, b)[1] for k in range(1, 5) for a, b in WINDOWS)
        print(f"{name}: largest std over TrixiParticles' std in the same window {ratio:.2f}")
    for name, c in runs[1:]:
        first, r0 = runs[0]
        d = max(abs(stats(c[k], a, b)[0] - stats(r0[k], a, b)[0]) for k in range(1, 5) for a, b in WINDOWS)
        print(f"{name} against {first}: largest difference of window means {d:.3f} ρ0gH")

def main():
    args = sys.argv[1:]
    plot = None
    if "--plot" in args:
        k = args.index("--plot"); plot = args[k + 1]; del args[k:k + 2]
    trixi, dc = references()
    runs = [(os.path.basename(os.path.normpath(d)), run(d)) for d in args]
    print(f"{'run':<20} {'sensor':<7} {'vs TrixiParticles':>18} {'vs De Courcy':>13}")
    for name, r in runs:
        for k in range(1, 5):
            print(f"{name:<20} dc_p{k:<3} {mean_abs(r[k], trixi[k]):>18.3f} {mean_abs(r[k], dc[k]):>13.3f}")
    windows(runs, trixi)
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(4, 1, figsize=(9, 11), sharex=True)
        for k, ax in zip(range(1, 5), axes):
            ax.plot(*zip(*trixi[k]), color="k", lw=1.2, label="TrixiParticles WCSPH, H/Δx 400")
            ax.plot(*zip(*dc[k]), color="0.55", lw=1.0, ls="--", label="De Courcy et al. 2024, H/Δx 400")
            for name, r in runs:
                ax.plot(*zip(*r[k]), lw=1.0, label=f"deltafish {name}")
            ax.axvspan(*WINDOW, color="0.93", zorder=0)
            ax.set_ylabel(f"P{k}: p/(ρ0 g H)")
            ax.set_xlim(2.0, 7.0)
            ax.set_ylim(-0.1, 2.0 if k < 4 else 1.0)
        axes[0].legend(fontsize=8, loc="upper right")
        axes[-1].set_xlabel("t √(g/H)")
        fig.tight_layout()
        fig.savefig(plot, dpi=110)

main()
