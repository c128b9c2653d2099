#!/usr/bin/python3
"""One table of frames per second (wall and virtual cluster) and image
difference against one rank, from the stats.jsonl of a single-rank run and
of parallel runs of the same frames.

usage: parallel-table.py SINGLE_DIR LABEL=PARALLEL_DIR [LABEL=PARALLEL_DIR ...]
"""
import json
import statistics
import sys


def lines(folder):
    with open(f"{folder}/stats.jsonl") as f:
        return [json.loads(line) for line in f if line.strip()]


def fps(ms):
    return 1000.0 / ms if ms > 0 else 0.0


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    single = [r["frame_ms"] for r in lines(argv[1])]
    s = statistics.median(single)
    print("| run | ranks | median frame, wall (ms) | fps, wall | median frame, virtual cluster (ms) "
          "| fps, virtual | pixels differing from 1 rank (worst frame) | lowest PSNR (dB) |")
    print("|---|---|---|---|---|---|---|---|")
    print(f"| single rank | 1 | {s:.1f} | {fps(s):.2f} | - | - | - | - |")
    for spec in argv[2:]:
        label, folder = spec.split("=", 1)
        rows = lines(folder)
        head = [r for r in rows if r["rank"] == 0]
        ranks = max(r["rank"] for r in rows) + 1
        wall = statistics.median(r["frame_ms"] for r in head)
        virt = statistics.median(r["virtual_frame_ms"] for r in head)
        diff = max(r.get("differing_share", float("nan")) for r in head)
        psnr = min(r.get("psnr", float("nan")) for r in head)
        print(f"| {label} | {ranks} | {wall:.1f} | {fps(wall):.2f} | {virt:.1f} | {fps(virt):.2f} "
              f"| {100 * diff:.4f} % | {psnr:.1f} |")
    print("(wall: this machine, every rank sharing its 2 cores; virtual: the same frames replayed as one-core nodes "
          "on a 1 Gbit link, from each rank's CPU time per stage, llvmpipe's threads included, and the bytes it "
          "sent; compare virtual with virtual)")


if __name__ == "__main__":
    main(sys.argv)
