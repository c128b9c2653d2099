#!/usr/bin/env bash
# Compositing optimisation figures (doc/compositing.md): region of interest
# on against off in sort-last at 2-6 ranks, the codec table per mode at 6
# ranks (every codec and auto), on N49 and Puget Sound, Turn and Zoom,
# 1280x1024, 1 px, tiles resident, virtual-cluster timing on the 1 Gbit model.
#   usage: scenarios/bench-compositing.sh [WORK] [PART...]
#   PART: roi, codecs, cheap, auto (default: roi codecs cheap); env
#   PARTERRA_DATA, FRAMES=12, RANKS="2 3 4 5 6", STORES="n49 puget",
#   PATHS="turn zoom", N=6; auto only: REPS=4, AGAINST=BINARY (another
#   parterra-render whose auto codec runs beside this one's)
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-out/bench-compositing}
shift || true
parts=${*:-roi codecs cheap}
reps=${REPS:-4}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-12}
ranks=${RANKS:-2 3 4 5 6}
stores=${STORES:-n49 puget}
paths=${PATHS:-turn zoom}
n=${N:-6}
. scenarios/bench-stores.sh "$work" "$data"

run() { # DIR RANKS ARGS...: one flight
  local dir=$1 ranks=$2
  shift 2
  mpirun --oversubscribe --bind-to none -n "$ranks" "$render" --frames "$frames" --size 1280x1024 \
    --threshold "${threshold:-1}" --complete --every 0 -o "$dir" "$@" >"$dir.log" 2>&1 ||
    { echo "failed: $*" >&2; cat "$dir.log" >&2; exit 1; }
}
# Medians over rank 0's frames: virtual ms and fps, codec ratio, MB sent,
# ROI ms, compress and decompress ms (slowest rank), the codecs used.
row() {
  /usr/bin/python3 - "$1" <<'EOF'
import collections, json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
head = [r for r in rows if r["rank"] == 0]
by = collections.defaultdict(list)
for r in rows:
    by[r["frame"]].append(r)
med = statistics.median
v = med(r["virtual_frame_ms"] for r in head)
def worst(key):
    return med(max(x.get(key, 0) for x in by[f["frame"]]) for f in head)
def worstTraced(stage):  # CPU time, what a one-core node spends (roi_ms in the line is wall time)
    return med(max(x.get("traced_ms", {}).get(stage, 0) for x in by[f["frame"]]) for f in head)
def ratio(f):
    raw = sum(x.get("codec_ratio", 0) * x["bytes_sent"] for x in by[f["frame"]])
    sent = sum(x["bytes_sent"] for x in by[f["frame"]] if x.get("codec_ratio", 0) > 0)
    return raw / sent if sent else 1.0
# The frame with no compositing at all: the slowest rank's own stages (traced CPU).
own = ("select", "upload", "clear", "draw", "roi", "readback")
bound = med(max(sum(x.get("traced_ms", {}).get(s, 0) for s in own) for x in by[f["frame"]]) for f in head)
count = collections.Counter(r.get("codec", "none") for r in head)
mb = med(sum(x["bytes_sent"] for x in by[f["frame"]]) for f in head) / 1e6
print(f"{v:.1f} | {1000 / v:.2f} | {bound:.1f} | {med(ratio(f) for f in head):.2f} | {mb:.2f} | {worstTraced('roi'):.2f} | "
      f"{worst('compress_ms'):.1f} | {worst('decompress_ms'):.1f} | {' '.join(f'{k} {c}' for k, c in sorted(count.items()))}")
EOF
}
header() {
  echo "| $1 | virtual ms | virtual fps | bound ms (no compositing) | codec ratio | MB sent per frame | roi CPU ms (slowest rank) | compress ms | decompress ms | codecs used |"
  echo "|---|---|---|---|---|---|---|---|---|---|"
}

for part in $parts; do
  case $part in
  roi)
    for store in $stores; do
      for path in $paths; do
        echo "## ROI, sort-last, $store $path: off against on (compositor auto, no codec)"
        header "ranks, roi"
        for r in $ranks; do
          for roi in off on; do
            d="$work/roi-$store-$path-$r-$roi"
            flag=""
            [ "$roi" = on ] && flag="--roi"
            run "$d" "$r" "$work/$store.store" --path "$path" --mode sort-last $flag
            echo "| $r, $roi | $(row "$d/stats.jsonl") |"
          done
        done
      done
    done
    ;;
  codecs)
    for store in $stores; do
      for path in $paths; do
        for mode in sort-first sort-last; do
          echo "## Codecs, $mode, $n ranks, ROI on, $store $path"
          header codec
          for codec in none rle64 rle-component rle-swizzle yuv420 yuv420-rle lz4 zstd auto auto-lossy; do
            d="$work/codec-$store-$path-$mode-$codec"
            extra=(--codec "$codec")
            [ "$codec" = auto-lossy ] && extra=(--codec auto --lossy)
            run "$d" "$n" "$work/$store.store" --path "$path" --mode "$mode" --roi "${extra[@]}"
            echo "| $codec | $(row "$d/stats.jsonl") |"
          done
        done
      done
    done
    ;;
  cheap)
    # Sort-first where drawing is cheap (4 px): can a codec beat the
    # uncompressed link limit (one full frame to rank 0 over 1 Gbit)?
    echo "## Sort-first, $n ranks, 4 px (cheap drawing), N49 Zoom"
    header codec
    for codec in none rle-swizzle yuv420-rle lz4 auto auto-lossy; do
      d="$work/cheap-$codec"
      extra=(--codec "$codec")
      [ "$codec" = auto-lossy ] && extra=(--codec auto --lossy)
      threshold=4 run "$d" "$n" "$work/n49.store" --path zoom --mode sort-first --roi "${extra[@]}"
      echo "| $codec | $(row "$d/stats.jsonl") |"
    done
    ;;
  auto)
    # auto against every fixed lossless codec, REPS runs each, interleaved
    # so that the machine's drift falls on all alike: medians over the runs
    # of each run's median frame and compositing time (the frame beyond the
    # slowest rank's own stages: what a codec changes).
    codecs="auto rle64 rle-component rle-swizzle lz4 zstd"
    [ -n "${AGAINST:-}" ] && codecs="against $codecs"
    for rep in $(seq "$reps"); do
      for store in $stores; do
        for path in $paths; do
          for mode in sort-first sort-last; do
            for codec in $codecs; do
              d="$work/auto-$store-$path-$mode-$codec-$rep"
              if [ "$codec" = against ]; then
                render="$AGAINST" run "$d" "$n" "$work/$store.store" --path "$path" --mode "$mode" --roi --codec auto
              else
                run "$d" "$n" "$work/$store.store" --path "$path" --mode "$mode" --roi --codec "$codec"
              fi
            done
          done
        done
      done
    done
    /usr/bin/python3 - "$work" $codecs <<'EOF'
import collections, glob, json, os, statistics, sys
work, codecs = sys.argv[1], sys.argv[2:]
autos = [c for c in codecs if c in ("auto", "against")]
fixed = [c for c in codecs if c not in autos]
own = ("select", "fetch", "balance", "upload", "clear", "draw", "roi", "readback")
runs = collections.defaultdict(lambda: collections.defaultdict(list))
for d in sorted(glob.glob(f"{work}/auto-*")):
    if not os.path.isdir(d):
        continue
    store, path, m1, m2, *rest = os.path.basename(d)[len("auto-"):].split("-")
    codec = "-".join(rest[:-1])
    rows = [json.loads(l) for l in open(f"{d}/stats.jsonl") if l.strip()]
    by = collections.defaultdict(list)
    for r in rows:
        by[r["frame"]].append(r)
    head = [r for r in rows if r["rank"] == 0]
    frame = statistics.median(r["virtual_frame_ms"] for r in head)
    comp = statistics.median(r["virtual_frame_ms"] - max(sum(x.get("traced_ms", {}).get(s, 0) for s in own)
                                                         for x in by[r["frame"]]) for r in head)
    runs[(store, path, f"{m1}-{m2}")][codec].append((frame, comp))
for k, name in ((0, "frame"), (1, "compositing")):
    count = max(len(v) for c in runs.values() for v in c.values())
    print(f"\n## Median {name} ms (the median of {count} runs' medians; best fixed codec in bold)\n")
    print("| case | " + " | ".join(codecs) + " | " + " | ".join(f"best / {a}" for a in autos) + " |")
    print("|---" * (len(codecs) + 1 + len(autos)) + "|")
    total = collections.Counter()
    for case in sorted(runs):
        med = {c: statistics.median(v[k] for v in runs[case][c]) for c in codecs}
        best = min(med[c] for c in fixed)
        total.update(med)
        cells = " | ".join(f"**{med[c]:.1f}**" if med[c] == best else f"{med[c]:.1f}" for c in codecs)
        print(f"| {' '.join(case)} | {cells} | " + " | ".join(f"{best / med[a]:.3f}" for a in autos) + " |")
    print("| total | " + " | ".join(f"{total[c]:.0f}" for c in codecs) + " |" + " |" * len(autos))
EOF
    ;;
  *)
    echo "unknown part $part (roi, codecs, cheap, auto)" >&2
    exit 2
    ;;
  esac
done
