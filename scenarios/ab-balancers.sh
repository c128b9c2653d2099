#!/usr/bin/env bash
# A/B of balancer settings (doc/balancing.md): each variant is one set of
# parterra-render flags (and optionally its own binary); every cell (mode x
# ranks x path) runs the variants one after another, REPS times, so the
# machine's drift falls on all of them alike. N49 in core (--complete),
# virtual-cluster timing. Prints per cell each variant's median imbalance
# (slowest rank's render time over the mean, frames after the first two)
# and the slowest rank's median draw CPU ms, then per mode the median over
# the cells and how many are at most 1.10. A variant whose flags hold
# "--balancer static", run twice or more, also gives the noise floor: its
# runs draw the same tiles on the same ranks, so their per-rank-frame ratio
# is noise, and the median of the slowest of N such over their mean is what
# a perfect balancer would measure on this machine.
#   usage: scenarios/ab-balancers.sh WORK NAME[@BINARY]=FLAGS [NAME[@BINARY]=FLAGS ...]
#   e.g.:  scenarios/ab-balancers.sh out/ab rect="--balancer lod-aware" \
#            frag="--balancer lod-aware --fill fragments" floor="--balancer static"
#   env: PARTERRA_DATA, FRAMES=30, SIZE=640x512, RANKS="2 4 6",
#        PATHS="turn zoom flyover", MODES="sort-first sort-last", REPS=2,
#        RENDER (the default binary: copy it, so a rebuild cannot land mid-run)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
work=$1
shift
data=${PARTERRA_DATA:-../shared/data}
. scenarios/bench-stores.sh "$work" "$data"
render=${RENDER:-$render}
names=() bins=() flags=()
for v in "$@"; do
  if [[ $v != *=* ]]; then
    echo "ab-balancers: '$v' is not NAME[@BINARY]=FLAGS" >&2
    exit 2
  fi
  head=${v%%=*}
  name=${head%%@*}
  bin=$render
  [[ $head == *@* ]] && bin=${head#*@}
  if [[ ! $name =~ ^[A-Za-z0-9_]+$ ]]; then
    echo "ab-balancers: variant name '$name' must be letters, digits or _" >&2
    exit 2
  fi
  [ -x "$bin" ] || { echo "ab-balancers: $bin is not an executable (variant $name)" >&2; exit 2; }
  names+=("$name") bins+=("$bin") flags+=("${v#*=}")
done
mkdir -p "$work/ab"
for rep in $(seq "${REPS:-2}"); do
  for m in ${MODES:-sort-first sort-last}; do for n in ${RANKS:-2 4 6}; do for p in ${PATHS:-turn zoom flyover}; do
    for i in "${!names[@]}"; do
      dir=$work/ab/$m.$n.$p.${names[$i]}.$rep
      echo "rep $rep: $m $n ranks $p ${names[$i]}" >&2
      read -r -a extra <<<"${flags[$i]}"
      mpirun --oversubscribe --bind-to none -n "$n" "${bins[$i]}" "$work/n49.store" --mode "$m" --path "$p" \
        --frames "${FRAMES:-30}" --size "${SIZE:-640x512}" --threshold 1 --complete --every 0 "${extra[@]}" \
        -o "$dir" >"$dir.log" 2>&1 || { echo "failed: see $dir.log" >&2; tail -5 "$dir.log" >&2; exit 1; }
    done
  done; done; done
done
/usr/bin/python3 - "$work/ab" "${names[@]}" -- "${flags[@]}" <<'EOF'
import collections, glob, json, math, os, random, statistics, sys
root = sys.argv[1]
split = sys.argv.index("--")
names, flags = sys.argv[2:split], sys.argv[split + 1:]
med = statistics.median
runs = collections.defaultdict(dict)  # (mode, ranks, path, name) -> rep -> {(frame, rank): line}
for d in glob.glob(os.path.join(root, "*")):
    parts = os.path.basename(d).split(".")
    if len(parts) != 5 or not os.path.isfile(os.path.join(d, "stats.jsonl")):
        continue
    m, n, p, name, rep = parts
    lines = [json.loads(l) for l in open(os.path.join(d, "stats.jsonl")) if l.strip()]
    runs[(m, int(n), p, name)][rep] = {(l["frame"], l["rank"]): l for l in lines if l["frame"] >= 2}
def frames(run):
    by = collections.defaultdict(list)
    for (f, _), l in run.items():
        by[f].append(l)
    return by.values()
def cell(runs_of):
    imb = [med(max(l["render_ms"] for l in f) / statistics.mean(l["render_ms"] for l in f) for f in frames(r))
           for r in runs_of.values()]
    draw = [med(max(l["traced_ms"].get("draw", 0) for l in f) for f in frames(r)) for r in runs_of.values()]
    return med(imb), med(draw)
cells = sorted({k[:3] for k in runs})
print("| mode | ranks | path | " + " | ".join(f"{n}: imbalance / slowest draw ms" for n in names) + " |")
print("|---|---|---|" + "---|" * len(names))
per_mode = collections.defaultdict(list)
for c in cells:
    row = []
    for n in names:
        if (c + (n,)) in runs:
            i, d = cell(runs[c + (n,)])
            per_mode[(c[0], n)].append(i)
            row.append(f"{i:.3f} / {d:.1f}")
        else:
            row.append("")
    print(f"| {c[0]} | {c[1]} | {c[2]} | " + " | ".join(row) + " |")
print()
for (m, n), v in sorted(per_mode.items()):
    print(f"{m}, {n}: median imbalance {med(v):.3f}, cells at most 1.10: {sum(x <= 1.10 for x in v)} of {len(v)}")
random.seed(1)
for n, f in zip(names, flags):
    if "--balancer static" not in f:
        continue
    print(f"\nNoise floor from '{n}' (two runs, same tiles on the same ranks):\n")
    print("| mode | ranks | path | render-time CV per rank-frame | noise-only imbalance |\n|---|---|---|---|---|")
    for c in cells:
        reps = runs.get(c + (n,), {})
        if len(reps) < 2:
            continue
        a, b = [reps[k] for k in sorted(reps)[:2]]
        logs = [math.log(a[k]["render_ms"] / b[k]["render_ms"]) for k in a
                if k in b and a[k]["render_ms"] > 0 and b[k]["render_ms"] > 0]
        if len(logs) < 2:
            continue
        cv = statistics.pstdev(logs) / math.sqrt(2)
        sims = []
        for _ in range(20000):
            x = [math.exp(random.gauss(0, cv)) for _ in range(c[1])]
            sims.append(max(x) / statistics.mean(x))
        print(f"| {c[0]} | {c[1]} | {c[2]} | {cv:.3f} | {med(sims):.3f} |")
EOF
