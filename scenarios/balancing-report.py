#!/usr/bin/env python3
"""The balancer comparison's report: RUNS/<case>.<mode>.<ranks>.<path>.<balancer>/stats.jsonl
(scenarios/compare-balancers.sh) into a markdown table, the issue's goals
checked against the figures, and per-frame imbalance plots beside it.
    usage: balancing-report.py RUNS REPORT.md"""
import collections
import json
import math
import os
import statistics
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# lod-aware-model: lod-aware with measured_costs = false (the model alone, blind to rank speed).
BALANCERS = ["static", "time-based", "lod-aware", "lod-aware-model", "cache-aware"]
CASES = ["in-core", "out-of-core", "unequal", "noise"]


def p99(values):
    s = sorted(values)
    return s[min(len(s) - 1, int(round(0.99 * (len(s) - 1))))]


def load(directory):
    lines = [json.loads(l) for l in open(os.path.join(directory, "stats.jsonl")) if l.strip()]
    head = [l for l in lines if l["rank"] == 0]
    per_rank = collections.defaultdict(float)
    for l in lines:
        per_rank[l["rank"]] += l.get("bytes_read", 0)
    by_frame = collections.defaultdict(dict)
    for l in lines:
        by_frame[l["frame"]][l["rank"]] = l["render_ms"]
    frames = [l["virtual_frame_ms"] for l in head]
    imbalance = [l["imbalance"] for l in head]
    return {
                "median_ms": statistics.median(frames[1:] or frames),
        "first_ms": frames[0],
        "p99_ms": p99(frames[1:] or frames),
        "imbalance": statistics.median(imbalance[1:] or imbalance),
        "imbalance_frames": imbalance,
        "mib_per_rank": statistics.mean(per_rank.values()) / 2**20,
        "mib_max_rank": max(per_rank.values()) / 2**20,
        "frames": len(head),
        "render_ms": [[by_frame[f][k] for k in sorted(by_frame[f])] for f in sorted(by_frame)],
    }


def main():
    runs, report = sys.argv[1], sys.argv[2]
    cells = {}
    for name in sorted(os.listdir(runs)):
        parts = name.split(".")
        path = os.path.join(runs, name)
        if len(parts) != 5 or not os.path.isfile(os.path.join(path, "stats.jsonl")):
            continue
        case, mode, ranks, route, balancer = parts
        cells[(case, mode, int(ranks), route, balancer)] = load(path)
    if not cells:
        sys.exit(f"balancing-report: no runs under {runs}")
    plots = os.path.join(os.path.dirname(os.path.abspath(report)), "plots")
    os.makedirs(plots, exist_ok=True)
    noise_rows = []
    for key, c in sorted(cells.items()):
        if key[0] != "noise" or ("in-core",) + key[1:] not in cells:
            continue
        first = cells[("in-core",) + key[1:]]["render_ms"]
        floor = []
        for a, b in zip(first, c["render_ms"]):
            ratios = [x / y for x, y in zip(a, b) if y > 0]
            if ratios:
                floor.append(max(ratios) / statistics.mean(ratios))
        if floor:
            noise_rows.append(f"| {key[1]} | {key[2]} | {key[3]} | {statistics.median(floor):.2f} |")
    groups = sorted({k[:4] for k in cells if k[0] != "noise"}, key=lambda k: (CASES.index(k[0]) if k[0] in CASES else 9, k[1], k[2], k[3]))
    out = ["# Balancer comparison", "",
           "Virtual-cluster frame time (1 Gbit model) on rank 0; imbalance: slowest rank's render time "
           "(select .. read-back, fetch waits) over the mean, per frame; MiB: store bytes read per rank "
           "(mean, and the most any rank read) over the flight. The first frame (cold: no history, so every balancer "
           "splits it as its frame-only rule does) is apart; median and p99 are over the frames after it.", "",
           "| case | mode | ranks | path | balancer | first ms | median ms | p99 ms | imbalance (median) | MiB/rank | MiB max rank |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for g in groups:
        fig, ax = plt.subplots(figsize=(6, 3))
        for b in BALANCERS:
            c = cells.get(g + (b,))
            if c is None:
                continue
            out.append(f"| {g[0]} | {g[1]} | {g[2]} | {g[3]} | {b} | {c['first_ms']:.0f} | {c['median_ms']:.1f} | {c['p99_ms']:.1f} | "
                       f"{c['imbalance']:.2f} | {c['mib_per_rank']:.1f} | {c['mib_max_rank']:.1f} |")
            ax.plot(range(len(c["imbalance_frames"])), c["imbalance_frames"], label=b)
        ax.set_title(f"{g[0]}, {g[1]}, {g[2]} ranks, {g[3]}")
        ax.set_xlabel("frame")
        ax.set_ylabel("imbalance")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(os.path.join(plots, "imbalance-" + ".".join(map(str, g)) + ".png"), dpi=80)
        plt.close(fig)

        # Per case and mode, over ranks and paths: each balancer's median frame
    # and p99 against static's (geometric mean of the ratios), its median
    # imbalance, and its bytes loaded against static's.
    def geomean(values):
        return math.exp(statistics.mean(math.log(v) for v in values)) if values else float("nan")

    out += ["", "## Summary per case and mode", "",
            "Over ranks and paths: median and p99 frame time as a ratio to static's in the same cell (geometric "
            "mean over the cells), the median of the cells' median imbalance, MiB read per rank as a ratio "
            "to static's.", "",
            "| case | mode | balancer | median / static | p99 / static | imbalance | MiB / static | cells |",
            "|---|---|---|---|---|---|---|---|"]
    for case in CASES:
        for mode in ("sort-first", "sort-last"):
            for b in BALANCERS:
                keys = [g for g in groups if g[0] == case and g[1] == mode and g + (b,) in cells and
                        g + ("static",) in cells]
                if not keys:
                    continue
                med = geomean([cells[g + (b,)]["median_ms"] / cells[g + ("static",)]["median_ms"] for g in keys])
                tail = geomean([cells[g + (b,)]["p99_ms"] / cells[g + ("static",)]["p99_ms"] for g in keys])
                imb = statistics.median(cells[g + (b,)]["imbalance"] for g in keys)
                mib = geomean([cells[g + (b,)]["mib_per_rank"] / cells[g + ("static",)]["mib_per_rank"]
                               for g in keys if cells[g + ("static",)]["mib_per_rank"] > 0])
                out.append(f"| {case} | {mode} | {b} | {med:.3f} | {tail:.3f} | {imb:.2f} | {mib:.3f} | {len(keys)} |")

    # The goals, cell by cell.
    def cell(g, b):
        return cells.get(g + (b,))

    checks = []
    for g in groups:
        case = g[0]
        lod, tb, st, ca = (cell(g, b) for b in ("lod-aware", "time-based", "static", "cache-aware"))
        model = cell(g, "lod-aware-model")
        label = f"{g[1]}, {g[2]} ranks, {g[3]}"
        if case == "in-core" and lod:
            checks.append(("in core: lod-aware imbalance <= 1.10", label, f"{lod['imbalance']:.2f}",
                           lod["imbalance"] <= 1.10))
        if case == "in-core" and model:
            checks.append(("in core: lod-aware, model alone, imbalance <= 1.10", label,
                           f"{model['imbalance']:.2f}", model["imbalance"] <= 1.10))
        if case == "in-core" and lod and ca:
            r = ca["median_ms"] / lod["median_ms"]
            checks.append(("in core: cache-aware within 10 % of lod-aware", label, f"{r:.2f}x", r <= 1.10))
        if case == "out-of-core" and g[1] == "sort-last" and tb and st:
            r = tb["median_ms"] / st["median_ms"]
            checks.append(("out of core, sort-last: time-based no better than static", label, f"{r:.2f}x",
                           r >= 0.95))
        if case == "unequal" and lod:
            for b, c in (("time-based", tb), ("cache-aware", ca)):
                if c:
                    r = c["median_ms"] / lod["median_ms"]
                    checks.append((f"unequal: {b} beats lod-aware", label, f"{r:.2f}x", r < 1.0))
        if case == "unequal" and model:
            for b, c in (("time-based", tb), ("cache-aware", ca)):
                if c:
                    r = c["median_ms"] / model["median_ms"]
                    checks.append((f"unequal: {b} beats lod-aware, model alone", label, f"{r:.2f}x", r < 1.0))
        if case == "out-of-core" and ca:
            others = [cell(g, b) for b in BALANCERS if b != "cache-aware" and cell(g, b)]
            if others:
                m = min(o["median_ms"] for o in others)
                p = min(o["p99_ms"] for o in others)
                checks.append(("out of core: cache-aware best median and p99", label,
                               f"{ca['median_ms'] / m:.2f}x / {ca['p99_ms'] / p:.2f}x of the best other",
                               ca["median_ms"] <= m and ca["p99_ms"] <= p))
            if lod:
                checks.append(("out of core: cache-aware loads less than lod-aware", label,
                               f"{ca['mib_per_rank']:.1f} vs {lod['mib_per_rank']:.1f} MiB/rank",
                               ca["mib_per_rank"] < lod["mib_per_rank"]))
    if noise_rows:
        out += ["", "## The noise floor of the imbalance", "",
                "The in-core static flight twice: the same frames, the same splits, so each rank's time differs "
                "between the two runs only by the machine's noise. Per frame, the imbalance of the ratios "
                "(run 1 over run 2, per rank; largest over mean) is the imbalance noise alone gives; median "
                "over the frames.", "", "| mode | ranks | path | noise imbalance |", "|---|---|---|---|"]
        out += noise_rows
    out += ["", "## The goals, cell by cell", "", "| goal | cell | measured | met |", "|---|---|---|---|"]
    for goal, label, measured, met in checks:
        out.append(f"| {goal} | {label} | {measured} | {'yes' if met else 'no'} |")
    met = collections.Counter((goal, ok) for goal, _, _, ok in checks)
    out += ["", "Summary: " + "; ".join(
        f"{goal}: {met[(goal, True)]} of {met[(goal, True)] + met[(goal, False)]}"
        for goal in dict.fromkeys(goal for goal, _, _, _ in checks))]
    out += ["", "Per-frame imbalance plots: `plots/imbalance-CASE.MODE.RANKS.PATH.png`.", ""]
    with open(report + ".partial", "w") as f:
        f.write("\n".join(out))
    os.replace(report + ".partial", report)


if __name__ == "__main__":
    main()
