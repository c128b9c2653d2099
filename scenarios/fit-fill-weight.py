#!/usr/bin/env python3
"""Fits the balancers' fill weight (fill_weight, doc/balancing.md) to measured frames.

Each rank-frame of the given parterra-render statistics is one sample of
  draw CPU ms = a * triangles + b * share_pixels + c
(least squares; the first frame of each run is left out: it uploads). The
fill weight is b / a: the triangles one pixel of a tile's screen rectangle
costs to fill on the machine and GL that drew them.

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


def main(paths):
    xs, ys = [], []
    for path in paths:
        try:
            with open(path) as f:
                for n, line in enumerate(f, 1):
                    try:
                        r = json.loads(line)
                        if r["frame"] < 1:
                            continue
                        draw = r.get("traced_ms", {}).get("draw", r["draw_ms"])
                        xs.append([float(r["triangles"]), float(r["share_pixels"])])
                        ys.append(float(draw))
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
    if a > 0 and b >= 0:
        print(f"fill_weight = {b / a:.3f}   (triangles a pixel)")
    else:
        print("no fill weight: the fit gives triangles no positive cost, or pixels a negative one")


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        print(__doc__.strip())
        sys.exit(0 if len(sys.argv) > 1 else 2)
    main(sys.argv[1:])
