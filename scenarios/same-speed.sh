#!/usr/bin/env bash
# Same speed: two builds' parterra-render on the same flights, run
# interleaved (old, new, old, new, ...) so the machine's drift falls on both
# alike. N49, 1280x1024, 1 px, tiles resident (--complete): one rank, and
# sort-first and sort-last on 3 ranks, Turn and Zoom. Per flight and build
# it prints the median over runs of each run's median wall frame
# (frame_ms, rank 0) and, in parallel runs, of its median virtual frame
# (virtual_frame_ms), with the runs' spread (min .. max of the run medians),
# and the new/old ratio of the medians.
#
#   usage: scenarios/same-speed.sh OLD_RENDER NEW_RENDER [WORK]
#          (PARTERRA_DATA, FRAMES=16, REPS=3, PATHS="turn zoom")
# Copy the binaries first, so that a rebuild cannot land mid-run.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
fi
old=$1
new=$2
work=${3:-out/same-speed}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-16}
reps=${REPS:-3}
paths=${PATHS:-turn zoom}
. scenarios/bench-stores.sh "$work" "$data"

cases=("single 1 --mode single" "sort-first 3 --mode sort-first" "sort-last 3 --mode sort-last")

fly() { # RENDER DIR RANKS ARGS...: one flight, its median wall and virtual ms
  local exe=$1 dir=$2 n=$3
  shift 3
  local launch=()
  [ "$n" -gt 1 ] && launch=(mpirun --oversubscribe --bind-to none -n "$n")
  "${launch[@]}" "$exe" "$work/n49.store" --frames "$frames" --size 1280x1024 --threshold 1 --complete --every 0 \
    -o "$dir" "$@" >/dev/null 2>&1 || { echo "same-speed: failed: $exe $*" >&2; exit 1; }
  python3 -c '
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
head = [r for r in rows if r["rank"] == 0][1:]  # the first frame compiles shaders
print(statistics.median(r["frame_ms"] for r in head), statistics.median(r["virtual_frame_ms"] for r in head))' \
    "$dir/stats.jsonl"
}

echo "| flight | old wall ms (runs) | new wall ms (runs) | new/old | old virtual ms | new virtual ms | new/old |"
echo "|---|---|---|---|---|---|---|"
for path in $paths; do
  for c in "${cases[@]}"; do
    read -r name n args <<<"$c"
    oldWall=() newWall=() oldVirt=() newVirt=()
    for ((r = 0; r < reps; r++)); do
      # shellcheck disable=SC2086
      read -r w v < <(fly "$old" "$work/old-$path-$name" "$n" --path "$path" $args)
      oldWall+=("$w") oldVirt+=("$v")
      # shellcheck disable=SC2086
      read -r w v < <(fly "$new" "$work/new-$path-$name" "$n" --path "$path" $args)
      newWall+=("$w") newVirt+=("$v")
    done
    python3 - "$path $name" "${oldWall[*]}" "${newWall[*]}" "${oldVirt[*]}" "${newVirt[*]}" <<'EOF'
import statistics, sys
name, ow, nw, ov, nv = sys.argv[1], *[[float(x) for x in a.split()] for a in sys.argv[2:]]
def cell(v): return f"{statistics.median(v):.1f} ({min(v):.1f}..{max(v):.1f})"
def ratio(a, b): return f"{statistics.median(b) / statistics.median(a):.3f}" if statistics.median(a) > 0 else "-"
virt = statistics.median(ov) > 0
print(f"| {name} | {cell(ow)} | {cell(nw)} | {ratio(ow, nw)} | "
      f"{cell(ov) if virt else '-'} | {cell(nv) if virt else '-'} | {ratio(ov, nv) if virt else '-'} |")
EOF
  done
done
