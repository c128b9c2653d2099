#!/usr/bin/env python3
"""Fits the balancers' fill weight (fill_weight, doc/balancing.md) to measured frames.

Each rank-frame of the given parterra-render statistics is one sample of
  draw CPU ms = a * triangles + b * share_pixels + c
where the draw is what the balancers see (upload, clear, draw, ROI and
read-back: llvmpipe rasterises as late as the read-back), fitted by least
squares twice: across all rank-frames with one constant, and within frames
(each frame's samples against its own means, as FillFit does on a run).
The first frame of each run is left out: it uploads. The fill weight is
b / a: the triangles one pixel of a tile's footprint costs to fill on the
machine and GL that drew them.

usage: scenarios/fit-fill-weight.py STATS.jsonl [STATS.jsonl ...]
"""
import json
import sys


def solve(m, v):
    """Solves the 3x3 system m x = v by Gaussian elimination with pivoting."""
    a = [row[:] + [v[i]] for i, row in enumerate(m)]
    for c in range(3):
        p = max(range(c, 3), key=lambda r: abs(a[r][c]))
        if abs(a[p][c]) < 1e-300:
            raise ValueError("the samples do not determine the fit (too few, or all alike)")
        a[c], a[p] = a[p], a[c]
        for r in range(3):
            if r != c:
                f = a[r][c] / a[c][c]
                a[r] = [x - f * y for x, y in zip(a[r], a[c])]
    return [a[i][3] / a[i][i] for i in range(3)]


def fit(xs, ys, columns):
    """Least squares of ys on the chosen columns of xs plus a constant; returns (coefficients, R^2)."""
    rows = [[x[c] for c in columns] + [1.0] for x in xs]
    k = len(columns) + 1
    m = [[sum(r[i] * r[j] for r in rows) for j in range(k)] for i in range(k)]
    v = [sum(r[i] * y for r, y in zip(rows, ys)) for i in range(k)]
    if k == 2:  # pad to 3x3 with an identity row for the solver
        m = [m[0] + [0.0], m[1] + [0.0], [0.0, 0.0, 1.0]]
        v = v + [0.0]
    coef = solve(m, v)[:k]
    mean = sum(ys) / len(ys)
    total = sum((y - mean) ** 2 for y in ys)
    resid = sum((y - sum(c * x for c, x in zip(coef, r))) ** 2 for r, y in zip(rows, ys))
    return coef, (1 - resid / total) if total > 0 else 0.0


def centred(xs, ys, frames):
    """The samples less their frame's means (frames: one key per sample)."""
    groups = {}
    for i, k in enumerate(frames):
        groups.setdefault(k, []).append(i)
    cx, cy = [], []
    for members in groups.values():
        if len(members) < 2:
            continue
        mx = [sum(xs[i][c] for i in members) / len(members) for c in range(2)]
        my = sum(ys[i] for i in members) / len(members)
        for i in members:
            cx.append([xs[i][0] - mx[0], xs[i][1] - mx[1]])
            cy.append(ys[i] - my)
    return cx, cy


def print_weight(a, b, where, how):
    """The fill weight b / a, or why there is none."""
    if a > 0 and b >= 0:
        print(f"fill_weight = {b / a:.3f}{where}{how}")
    else:
        print(f"no fill weight{where}: the fit gives triangles no positive cost, or pixels a negative one")


def main(paths):
    xs, ys, frames = [], [], []
    for path in paths:
        try:
            with open(path) as f:
                for n, line in enumerate(f, 1):
                    try:
                        r = json.loads(line)
                        if r["frame"] < 1:
                            continue
                        traced = r.get("traced_ms", {})
                        draw = sum(float(traced.get(s, 0.0)) for s in ("upload", "clear", "draw", "roi",
                                                                      "readback")) if traced else r["draw_ms"]
                        xs.append([float(r["triangles"]), float(r["share_pixels"])])
                        ys.append(float(draw))
                        frames.append((path, r["frame"]))
                    except (ValueError, KeyError, TypeError) as e:
                        sys.exit(f"fit-fill-weight: {path}:{n}: not a parterra-render statistics line ({e})")
        except OSError as e:
            sys.exit(f"fit-fill-weight: {path}: {e.strerror}")
    if len(ys) < 4:
        sys.exit(f"fit-fill-weight: {len(ys)} rank-frames after the first frames; need at least 4")
    try:
        (a, b, c), r2 = fit(xs, ys, [0, 1])
        (a1, c1), r2t = fit(xs, ys, [0])
    except ValueError as e:
        sys.exit(f"fit-fill-weight: {e}")
    print(f"{len(ys)} rank-frames from {len(paths)} file(s)")
    print(f"triangles alone:      draw ms = {a1 * 1e6:.1f} ns x triangles + {c1:.2f}   R^2 {r2t:.3f}")
    print(f"triangles and pixels: draw ms = {a * 1e6:.1f} ns x triangles + {b * 1e6:.2f} ns x pixels + {c:.2f}"
          f"   R^2 {r2:.3f}")
    print_weight(a, b, "", "   (triangles a pixel)")
    cx, cy = centred(xs, ys, frames)
    tt = sum(x[0] * x[0] for x in cx)
    pp = sum(x[1] * x[1] for x in cx)
    tp = sum(x[0] * x[1] for x in cx)
    ty = sum(x[0] * y for x, y in zip(cx, cy))
    py = sum(x[1] * y for x, y in zip(cx, cy))
    det = tt * pp - tp * tp
    if len(cy) < 4 or det <= 1e-12 * max(tt * pp, 1e-300):
        print("within frames: the samples do not determine the fit (too few, or triangles and pixels alike)")
        return
    aw, bw = (ty * pp - py * tp) / det, (py * tt - ty * tp) / det
    yy = sum(y * y for y in cy)
    r2w = 1 - (yy - aw * ty - bw * py) / yy if yy > 0 else 0.0
    print(f"within frames:        draw ms = {aw * 1e6:.1f} ns x triangles + {bw * 1e6:.2f} ns x pixels + c_frame"
          f"   R^2 {r2w:.3f} (of the differences between ranks)")
    print_weight(aw, bw, " within frames", "   (what fill_weight = auto fits)")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) > 1 else 2)
    main(sys.argv[1:])
