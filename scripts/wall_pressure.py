#!/usr/bin/env python3
"""Pressure on the far wall of the dam break at several heights, against Buchner's P1 and two
published δ-SPH computations of the same tank.

usage: wall_pressure.py RUN_DIR [RUN_DIR_2X] [--plot FILE.png [--title TEXT]] [--shifted-plot FILE.png]
(--plot draws the last run given; --shifted-plot draws `p1` and `p1_shifted` of every run, labelled
by directory name, against Marrone 2011's P1 and Buchner's record: docs/validation/dam_break.md)

RUN_DIR is a `cases/dam_break.toml` run; its series.csv has the probe columns `p1` (0.267 H,
reference-data.md's P1) and `pw_<k>` at y = k/1000 H on the far wall (the case file lists them).
Printed: p/(ρ0 g H) at each probe height at the reference times below, beside the references at
that height, and the mean over Buchner's plateau window 3.2–5.2.

References: assets/reference/dam_break_wall_pressure.csv (De Courcy et al. 2024's δ-SPH at
H/Δx = 400 at 0.010, 0.100 and 0.267 H; Marrone et al. 2011's δ-SPH P1 at H/Δx = 320), and
Buchner (2002) via reference-data.md: first peak 0.69 at 2.77, plateau 0.54 over 3.2–5.2.
"""
import csv, os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from plot_series import read  # noqa: E402

G, H, RHO = 9.81, 0.6, 1000.0
REF = "assets/reference/dam_break_wall_pressure.csv"


def references():
    """{("de_courcy_2024", y/H) or ("marrone_2011", None): [(t*, p*), ...]}"""
    out = {}
    with open(REF) as f:
        rows = list(csv.DictReader(l for l in f if not l.startswith("#")))
    for r in rows:
        key = (r["source"], float(r["y_over_H"]) if r["y_over_H"] else None)
        out.setdefault(key, []).append((float(r["t_star"]), float(r["p_star"])))
    return out


REFS = references()
TIMES = [t for t, _ in REFS[("marrone_2011", None)]]


def series(d):
    head, rows = read(f"{d}/series.csv")
    return {h: [row[k] for row in rows] for k, h in enumerate(head)}


def probes(s):
    """(y/H, column) for every wall probe of the run, lowest first."""
    out = [(int(k[3:]) / 1000.0, k) for k in s if k.startswith("pw_")]
    if "p1" in s:
        out.append((0.267, "p1"))
    return sorted(out)


def mean(s, col, a, b):
    """Mean p/(ρ0 g H) of the column over t√(g/H) in [a, b]."""
    tt = [t * (G / H) ** 0.5 for t in s["t"]]
    v = [p / (RHO * G * H) for t, p in zip(tt, s[col]) if a <= t <= b]
    return sum(v) / len(v) if v else float("nan")


def at(s, col, ts, width=0.05):
    """The mean over t√(g/H) in [ts − width, ts + width] (the runs ring acoustically)."""
    return mean(s, col, ts - width, ts + width)


def report(d):
    s = series(d)
    print(f"== {d}: p/(ρ0 g H), mean over t√(g/H) ± 0.05 at each time")
    print("y/H     " + " ".join(f"{t:>6.2f}" for t in TIMES) + "   mean 3.2–5.2")
    for y, col in probes(s):
        print(f"{y:5.3f}   " + " ".join(f"{at(s, col, t):6.2f}" for t in TIMES) + f"   {mean(s, col, 3.2, 5.2):6.2f}")
        ref = REFS.get(("de_courcy_2024", y))
        if ref:
            print("  De Courcy " + " ".join(f"{p:6.2f}" for _, p in ref))
    print("Marrone P1  " + " ".join(f"{p:6.2f}" for _, p in REFS[("marrone_2011", None)]) + "   Buchner plateau 0.54")
    if "p1_shifted" in s:
        print("p1_shifted  " + " ".join(f"{at(s, 'p1_shifted', t):6.2f}" for t in TIMES) + f"   {mean(s, 'p1_shifted', 3.2, 5.2):6.2f}")
    return s


def plot_shifted(runs, names, path):
    """`p1` and `p1_shifted` of each run against Marrone 2011's P1 and Buchner's record."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.2, 4.0), dpi=110)
    for k, (s, name) in enumerate(zip(runs, names)):
        tt = [t * (G / H) ** 0.5 for t in s["t"]]
        for col, ls in (("p1", ":"), ("p1_shifted", "-")):
            if col in s:
                ax.plot(tt, [p / (RHO * G * H) for p in s[col]], ls, color=f"C{k}", lw=0.8, label=f"{name}: {col}")
    ax.plot(*zip(*REFS[("marrone_2011", None)]), "k^", mfc="none", label="Marrone 2011 P1 (H/Δx 320)")
    ax.plot([2.77], [0.69], "k*", ms=11, label="Buchner: first peak")
    ax.hlines(0.54, 3.2, 5.2, colors="k", lw=1.5, label="Buchner: plateau")
    ax.plot([5.8], [0.855], "kx", ms=9, label="Buchner: second peak")
    ax.set_xlim(2.3, 7.5); ax.set_ylim(-0.3, 1.8)
    ax.set_xlabel("t √(g/H)"); ax.set_ylabel("p / (ρ0 g H)"); ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    ax.set_title("P1 at its centre (0.267 H) and on a 0.09 m sensor below it (p1_shifted)")
    fig.tight_layout(); fig.savefig(path)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    opt = lambda name: sys.argv[sys.argv.index(name) + 1] if name in sys.argv else None
    plot, title, shifted = opt("--plot"), opt("--title"), opt("--shifted-plot")
    args = [a for a in args if a not in (plot, title, shifted)]
    runs = [report(d) for d in args]
    if shifted:
        plot_shifted(runs, [os.path.basename(os.path.normpath(d)) for d in args], shifted)
    if plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7.2, 4.2), dpi=110)
        s = runs[-1]
        tt = [t * (G / H) ** 0.5 for t in s["t"]]
        for k, (y, col) in enumerate(probes(s)):
            c = f"C{k}"
            ax.plot(tt, [p / (RHO * G * H) for p in s[col]], c, lw=0.7, label=f"deltafish y = {y:.3f} H")
            ref = REFS.get(("de_courcy_2024", y))
            if ref:
                ax.plot(*zip(*ref), "o", color=c, mfc="none", label=f"De Courcy 2024, y = {y:.3f} H")
        ax.plot(*zip(*REFS[("marrone_2011", None)]), "k^", mfc="none", label="Marrone 2011 P1 (H/Δx 320)")
        ax.plot([2.77], [0.69], "k*", ms=11, label="Buchner: first peak")
        ax.hlines(0.54, 3.2, 5.2, colors="k", lw=1.5, label="Buchner: plateau")
        ax.set_xlim(2.3, 6.0); ax.set_ylim(-0.2, 2.5)
        ax.set_xlabel("t √(g/H)"); ax.set_ylabel("p / (ρ0 g H)"); ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5, ncol=2)
        ax.set_title(title or "Dam break: pressure on the far wall by height")
        fig.tight_layout(); fig.savefig(plot)


main()
