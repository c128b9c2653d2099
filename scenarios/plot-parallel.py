#!/usr/bin/python3
"""Plots of scenarios/bench-parallel.sh's runs (thesis figs. 4.10-4.11):
frames per second against ranks (wall and virtual cluster, with the
transmit-only and no-rendering curves and the 1 Gbit link limit), and
stacked per-stage bars of the slowest rank's traced time per rank count.

usage: plot-parallel.py WORK STORE PATH OUT_PREFIX   (WORK holds STORE-PATH-MODE[-BENCH]-N/stats.jsonl)
"""
import json
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

STAGES = ["select", "upload", "clear", "draw", "readback", "compress", "transmit", "wait", "decompress",
          "composite", "assemble"]
LINK = 115e6  # bytes/s
FRAME = 1280 * 1024 * 4


def load(folder):
    path = os.path.join(folder, "stats.jsonl")
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def series(work, store, path, mode, bench, ranks):
    wall, virt = [], []
    for n in ranks:
        name = f"{store}-{path}-{mode}" + (f"-{bench}" if bench else "") + f"-{n}"
        rows = load(os.path.join(work, name))
        if rows is None:
            wall.append(float("nan"))
            virt.append(float("nan"))
            continue
        head = [r for r in rows if r["rank"] == 0]
        wall.append(1000 / statistics.median(r["frame_ms"] for r in head))
        virt.append(1000 / statistics.median(r["virtual_frame_ms"] for r in head))
    return wall, virt


def stages(work, store, path, mode, ranks):
    out = {s: [] for s in STAGES}
    for n in ranks:
        rows = load(os.path.join(work, f"{store}-{path}-{mode}-{n}")) or []
        frames = sorted({r["frame"] for r in rows})
        for s in STAGES:
            per = [max(r.get("traced_ms", {}).get(s, 0.0) for r in rows if r["frame"] == f) for f in frames]
            out[s].append(statistics.median(per) if per else 0.0)
    return out


def main(argv):
    if len(argv) != 5:
        sys.exit(__doc__)
    work, store, path, prefix = argv[1:]
    ranks = [1, 2, 3, 4, 5, 6]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, mode in zip(axes, ["sort-first", "sort-last"]):
        wall, virt = series(work, store, path, mode, None, ranks)
        ax.plot(ranks, virt, "o-", label="virtual cluster")
        ax.plot(ranks, wall, "s--", label="wall (2 cores)")
        for bench, style in [("transmit-only", "^:"), ("no-render", "v:")]:
            _, v = series(work, store, path, mode, bench, ranks)
            ax.plot(ranks, v, style, label=f"{bench} (virtual)")
        bytes_per_frame = FRAME * (1 if mode == "sort-first" else 2)
        limit = [LINK / (bytes_per_frame * (n - 1) / n) if n > 1 else float("nan") for n in ranks]
        ax.plot(ranks, limit, "k-", lw=0.8, label="link limit (115 MB/s)")
        ax.set_title(f"{store} {path}, {mode}")
        ax.set_xlabel("ranks")
        ax.set_ylabel("frames per second")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{prefix}-fps.png", dpi=110)
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, mode in zip(axes, ["sort-first", "sort-last"]):
        data = stages(work, store, path, mode, ranks)
        bottom = [0.0] * len(ranks)
        for s in STAGES:
            if max(data[s]) <= 0:
                continue
            ax.bar(ranks, data[s], bottom=bottom, label=s)
            bottom = [b + v for b, v in zip(bottom, data[s])]
        ax.set_title(f"{store} {path}, {mode}: slowest rank per stage (traced)")
        ax.set_xlabel("ranks")
        ax.set_ylabel("ms")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{prefix}-stages.png", dpi=110)
    print(f"wrote {prefix}-fps.png and {prefix}-stages.png")


if __name__ == "__main__":
    main(sys.argv)
