#!/usr/bin/env python3
"""Richardson extrapolation of a fish's cruising speed from three resolutions.

usage: richardson.py COARSE MEDIUM FINE [--ratio R] [--last K] [--body NAME] [--period T]
       richardson.py --values S1 S2 S3 [--ratio R]

Each run's cruising speed is the mean over its last K whole periods (default 3;
cycle_means.py). With the spacing refined by R (default 2) from one run to the next, the
observed order is p = ln((S2 − S1) / (S3 − S2)) / ln R, the extrapolated speed
S∞ = S3 + (S3 − S2) / (R^p − 1), and the band is Roache's grid convergence index of the finest
run, GCI = 1.25 |(S3 − S2) / S3| / (R^p − 1) (Roache 1998, "Verification and Validation in
Computational Science and Engineering", ch. 5): S∞ is quoted as S3 (1 ± GCI). When the three
oscillate (S2 − S1 and S3 − S2 of opposite signs) or diverge (|S3 − S2| ≥ |S2 − S1|) no order
can be had: the script says which and gives the spread of the three instead. Prints each run's last periods too,
so that a run still gaining more than 1 % a period shows.
"""
import argparse, math, os, sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from cycle_means import cruising_speed  # noqa: E402


def richardson(s1, s2, s3, r):
    """(p, S∞, GCI of the finest), or the reason there is none: "oscillating" (the two changes
    of opposite signs) or "diverging" (the second change at least as large as the first)."""
    d12, d23 = s2 - s1, s3 - s2
    if d23 == 0.0:
        return (math.inf, s3, 0.0)
    q = d12 / d23
    if q <= 0.0:
        return "oscillating"
    p = math.log(q) / math.log(r)
    if p <= 0.0:
        return "diverging"
    e = r**p - 1.0
    return p, s3 + d23 / e, 1.25 * abs(d23 / s3) / e


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="*")
    ap.add_argument("--values", nargs=3, type=float, metavar=("S1", "S2", "S3"))
    ap.add_argument("--ratio", type=float, default=2.0)
    ap.add_argument("--last", type=int, default=3)
    ap.add_argument("--body", default=None)
    ap.add_argument("--period", type=float, default=0.278)
    a = ap.parse_args()
    if a.values:
        s = a.values
    elif len(a.runs) == 3:
        s = []
        for d in a.runs:
            v, mean = cruising_speed(d, a.body, a.period, a.last)
            gain = 100 * (v[-1] / v[-2] - 1) if len(v) > 1 else float("nan")
            print(f"{d}: {len(v)} periods, last {a.last} {mean:.4f} m/s, last period {gain:+.1f} %")
            s.append(mean)
    else:
        sys.exit("give three run directories, coarse to fine, or --values S1 S2 S3")
    s1, s2, s3 = s
    print(f"changes: {100 * (s2 / s1 - 1):+.2f} % then {100 * (s3 / s2 - 1):+.2f} %")
    r = richardson(s1, s2, s3, a.ratio)
    if isinstance(r, str):
        lo, hi = min(s), max(s)
        print(f"{r}: no order and no extrapolation; the three lie in {lo:.4f}–{hi:.4f} m/s "
              f"(±{50 * (hi - lo) / s3:.1f} % of the finest)")
        return
    p, s_inf, gci = r
    print(f"observed order p = {p:.2f}; extrapolated {s_inf:.4f} m/s; GCI of the finest {100 * gci:.1f} %: "
          f"{s3 * (1 - gci):.4f}–{s3 * (1 + gci):.4f} m/s")


if __name__ == "__main__":
    main()
