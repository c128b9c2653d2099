#!/usr/bin/python3
"""The scaling model's predictions (scenarios/predict-scaling.sh) as fps
against nodes: one panel per link (1 Gbit, 10 Gbit), a curve per mode with
its best compositor and hybrid group size at each node count, auto (the best
configuration at each count), and the drawing-only curves (thesis fig. 4.11
extended).

usage: plot-scaling.py ONE_GBIT.csv TEN_GBIT.csv OUT.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def load(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def best(rows, keep, value="frame_ms"):
    out = {}
    for r in rows:
        if keep(r):
            n = int(r["ranks"])
            ms = float(r[value])
            if n not in out or ms < out[n]:
                out[n] = ms
    ns = sorted(out)
    return ns, [1e3 / out[n] for n in ns]


def panel(ax, rows, title):
    for mode, colour in (("sort-first", "tab:blue"), ("sort-last", "tab:red"), ("hybrid", "tab:green")):
        ns, fps = best(rows, lambda r, m=mode: r["mode"] == m)
        ax.plot(ns, fps, "-o", color=colour, label=f"{mode} (best compositor{', group size' if mode == 'hybrid' else ''})")
        if mode != "hybrid":
            ns, fps = best(rows, lambda r, m=mode: r["mode"] == m, "draw_ms")
            ax.plot(ns, fps, ":", color=colour, label=f"{mode}, drawing only")
    ns, fps = best(rows, lambda r: True)
    ax.plot(ns, fps, "k--", linewidth=2, label="auto (the model's best)")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("nodes")
    ax.set_ylabel("frames per second (predicted)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)


def main():
    one, ten, out = sys.argv[1:4]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5), sharey=False)
    panel(axes[0], load(one), "1 Gbit (115 MB/s, 50 us)")
    panel(axes[1], load(ten), "10 Gbit (1150 MB/s, 50 us)")
    fig.tight_layout()
    fig.savefig(out, dpi=110)


if __name__ == "__main__":
    main()
