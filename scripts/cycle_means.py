#!/usr/bin/env python3
"""Cycle means of a body's columns in bodies.csv (one row per step), weighted by Δt.

usage: cycle_means.py RUN_DIR [--body NAME] [--period T] [--last K] [--parts]
Prints, per tail-beat period, the mean surge speed vx, force fx (thrust − drag), and power
(with --parts also fx's pressure and viscous parts, and the pressure part by quarters of
the body, head first, where bodies.csv has them);
then the mean over the last K periods (default 3): the cruising speed of a free fish, the net
thrust of a towed one. With --settle TOL (a fraction, e.g. 0.01) it also says from which period
on the speed has settled: the earliest period k such that periods k..n (at least three) all lie
within ±TOL of their own mean, and how often the cycle-mean force changes sign over them (a
cruising fish's thrust and drag balance, so fx swings about zero).
"""
import argparse, csv, os, sys


def read_bodies(run_dir):
    """bodies.csv of a run: the column names (units dropped) and the rows as floats."""
    rows = list(csv.reader(open(os.path.join(run_dir, "bodies.csv"))))
    return [c.split(" [")[0] for c in rows[0]], [list(map(float, r)) for r in rows[1:] if r]


def period_means(names, data, cols, period):
    """Per whole period, the Δt-weighted mean of each column index in cols."""
    it, idt = names.index("t"), names.index("dt")
    out = []
    for k in range(int(data[-1][it] / period + 1e-6)):
        lo, hi = k * period, (k + 1) * period + 1e-9
        sel = [r for r in data if lo < r[it] <= hi]
        w = sum(r[idt] for r in sel)
        out.append([sum(r[c] * r[idt] for r in sel) / w for c in cols])
    return out


def cruising_speed(run_dir, body=None, period=0.278, last=3):
    """(per-period mean speeds, mean of the last `last`) of a run's body (the first by default)."""
    names, data = read_bodies(run_dir)
    body = body or names[3].split(".")[1]
    v = [m[0] for m in period_means(names, data, [names.index(f"body.{body}.vx")], period)]
    if len(v) < last:
        sys.exit(f"only {len(v)} whole periods in {run_dir}")
    return v, sum(v[-last:]) / last


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--body", default=None)
    ap.add_argument("--period", type=float, default=0.278)
    ap.add_argument("--last", type=int, default=3)
    ap.add_argument("--settle", type=float, default=None, metavar="TOL")
    ap.add_argument("--parts", action="store_true", help="also print fx_pressure and fx_viscous")
    a = ap.parse_args()
    names, data = read_bodies(a.run_dir)
    body = a.body or names[3].split(".")[1]
    col = lambda q: names.index(f"body.{body}.{q}")
    quarters = f"body.{body}.fx_pressure_q1" in names
    extra = [col("fx_pressure"), col("fx_viscous")] if a.parts else []
    if a.parts and quarters:
        extra += [col(f"fx_pressure_q{j}") for j in range(1, 5)]
    means = period_means(names, data, [col("vx"), col("fx"), col("power")] + extra, a.period)
    for k, m in enumerate(means):
        parts = ""
        if a.parts:
            parts = f"  (pressure {m[3]:+.4f}, viscous {m[4]:+.4f})"
            if quarters:
                parts += "  quarters " + " ".join(f"{x:+.3f}" for x in m[5:9])
        print(f"period {k + 1:2d}: vx {m[0]:.4f} m/s  fx {m[1]:+.4f} N/m{parts}  power {m[2]:.3f} W/m")
    if a.settle is not None:
        v = [m[0] for m in means]
        settled = None  # (first period index, mean speed over it and after)
        for k in range(len(v) - 2):  # at least three periods
            tail = v[k:]
            mean = sum(tail) / len(tail)
            if all(abs(x - mean) <= a.settle * mean for x in tail):
                settled = (k, mean)
                break
        if settled is None:
            print(f"not settled: no run of three or more final periods within ±{100 * a.settle:g} %")
        else:
            k, mean = settled
            f = [m[1] for m in means[k:]]
            flips = sum(1 for x, y in zip(f, f[1:]) if (x > 0) != (y > 0))
            print(f"settled from period {k + 1} (periods {k + 1}-{len(v)} within ±{100 * a.settle:g} % of {mean:.4f} m/s); fx changes sign {flips} times over them")
    if len(means) >= a.last:
        last = means[-a.last:]
        v, f, p = (sum(m[i] for m in last) / a.last for i in range(3))
        print(f"last {a.last} periods: vx {v:.4f} m/s  fx {f:+.4f} N/m  power {p:.3f} W/m")
    else:
        sys.exit(f"only {len(means)} whole periods in {a.run_dir}")


if __name__ == "__main__":
    main()
