#!/usr/bin/python3
"""Plot parterra-render's speed-vs-error.csv: frame time and image error per
pixel threshold, against the full-resolution reference.

    scenarios/plot-speed-error.py OUT/speed-vs-error.csv OUT/speed-vs-error.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def main(csv_path: str, png_path: str) -> int:
    with open(csv_path, newline="") as f:
        rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(f)]
    if not rows:
        print(f"{csv_path}: no rows", file=sys.stderr)
        return 1
    ref = next((r for r in rows if r["threshold_px"] == 0), None)
    lod = [r for r in rows if r["threshold_px"] > 0]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    ax[0].plot([r["median_frame_ms"] for r in lod], [r["psnr_db"] for r in lod], "o-", color="tab:blue")
    for r in lod:
        ax[0].annotate(f'{r["threshold_px"]:g} px', (r["median_frame_ms"], r["psnr_db"]),
                       textcoords="offset points", xytext=(5, 4))
    if ref:
        ax[0].axvline(ref["median_frame_ms"], color="gray", ls="--", label="full resolution")
        ax[0].legend()
    ax[0].set_xlabel("median frame time (ms)")
    ax[0].set_ylabel("PSNR against full resolution (dB)")
    ax[0].set_title("speed against error")
    ax[1].plot([r["threshold_px"] for r in lod], [r["median_triangles"] / 1e6 for r in lod], "s-", color="tab:green")
    if ref:
        ax[1].axhline(ref["median_triangles"] / 1e6, color="gray", ls="--", label="full resolution")
        ax[1].legend()
    ax[1].set_xscale("log", base=2)
    ax[1].set_xlabel("screen-space error threshold (px)")
    ax[1].set_ylabel("triangles per frame (millions)")
    ax[1].set_title("what the scene needs")
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    print(f"wrote {png_path}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
