#!/usr/bin/env python3
"""Plot series.csv columns of several runs: the figures in README.md.

usage: plot_series.py OUT.png COLUMN "TITLE" LABEL=RUN_DIR [LABEL=RUN_DIR ...] [--ref EXPR]
"""
import csv, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

def read(path):
    with open(path) as f:
        r = csv.reader(f)
        head = [h.split(" [")[0] for h in next(r)]
        rows = [[float(v) for v in row] for row in r if row]
    return head, rows

def main():
    out, col, title, *runs = sys.argv[1:]
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=110)
    for spec in runs:
        label, d = spec.split("=", 1)
        head, rows = read(f"{d}/series.csv")
        k = head.index(col)
        ax.plot([r[0] for r in rows], [r[k] for r in rows], label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(col)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out)

if __name__ == "__main__":
    main()
