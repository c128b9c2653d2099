#!/usr/bin/env bash
# Validates the virtual-cluster model against the emulated 1 Gbit network
# (scenarios/cluster-1gbit.sh): on each emulated node the rank rasterises on
# its calling thread (LP_NUM_THREADS=0), so it is a one-core node, and the
# measured frame time on rank 0 is compared with the model's replay of the
# same frames' traces, plain, with region of interest and with ROI and the
# automatic codec. Also the transmit-only frames at 2-6 ranks (RANKS="" skips them).
#   usage: scenarios/validate-link-model.sh STORE [WORK]   (root; FRAMES=12, RANKS="2 3 4 5 6")
set -euo pipefail
cd "$(dirname "$0")/.."
store=${1:?usage: validate-link-model.sh STORE [WORK]}
work=${2:-out/validate-link-model}
frames=${FRAMES:-12}
ranks=${RANKS-2 3 4 5 6}
render=$(pwd)/build/tools/parterra-render
store=$(cd "$store" && pwd)
mkdir -p "$work"
work=$(cd "$work" && pwd)

compare() { # DIR LABEL: median measured and virtual frame time of rank 0, and their ratio
  python3 - "$1" "$2" <<'PY'
import json, statistics, sys
rows = [json.loads(l) for l in open(sys.argv[1] + "/stats.jsonl") if l.strip()]
head = [r for r in rows if r["rank"] == 0][1:]  # the first frame carries the shader compile
ranks = max(r["rank"] for r in rows) + 1
w = statistics.median(r["frame_ms"] for r in head)
v = statistics.median(r["virtual_frame_ms"] for r in head)
print(f"| {sys.argv[2]} | {ranks} | {w:.1f} | {v:.1f} | {v / w:.2f} |")
PY
}

echo "| run | ranks | measured frame, emulated 1 Gbit (ms) | virtual frame (ms) | virtual / measured |"
echo "|---|---|---|---|---|"
for mode in sort-first sort-last; do
  # Plain, with region of interest, and with ROI and the automatic codec.
  for variant in plain roi roi-auto; do
    case $variant in
    plain) extra=() ;;
    roi) extra=(--roi) ;;
    roi-auto) extra=(--roi --codec auto) ;;
    esac
    d="$work/$mode-2-$variant"
    scenarios/cluster-1gbit.sh -x LP_NUM_THREADS=0 2 -- "$render" "$store" --mode "$mode" --path turn \
      --frames "$frames" --size 1280x1024 --complete --every 0 "${extra[@]}" -o "$d" >/dev/null 2>"$d.log" ||
      { cat "$d.log" >&2; exit 1; }
    compare "$d" "$mode, Turn, $variant"
  done
done
for mode in sort-first sort-last; do
  for n in $ranks; do
    d="$work/$mode-transmit-only-$n"
    scenarios/cluster-1gbit.sh "$n" -- "$render" "$store" --mode "$mode" --benchmark transmit-only --path turn \
      --frames "$frames" --size 1280x1024 --every 0 -o "$d" >/dev/null 2>"$d.log" || { cat "$d.log" >&2; exit 1; }
    compare "$d" "$mode, transmit only"
  done
done
