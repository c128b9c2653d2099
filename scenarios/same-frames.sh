#!/usr/bin/env bash
# Same frames: renders a fixed set of flights with two builds and compares
# every written frame byte for byte (the PNG files, and their pixels when
# the files differ). A refactoring must leave them all equal.
#
# The set: N49 (the 2x1 SRTM mosaic) and Puget Sound; Turn, Zoom and Fly
# Over; one rank, sort-first at 3 ranks, sort-last at 2, 3 and 5 ranks with
# each compositor (serial, direct-send, binary-swap), sort-last at 3 ranks
# with ROI and codec auto, and rank colours (sort-first 3, sort-last 3).
# Every flight waits for its tiles (--complete), so its frames do not depend
# on when the loaders finish. Both builds render the stores NEW_BUILD tiled.
#
#   usage: scenarios/same-frames.sh OLD_BUILD NEW_BUILD [WORK]
#          (PARTERRA_DATA, FRAMES=4, SIZE=640x512, STORES="n49 puget",
#           PATHS="turn zoom flyover")
# Prints one line per flight (equal / DIFFERENT) and a summary; exits 1 if
# any frame differs or a flight fails.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
old=$1
new=$2
work=${3:-out/same-frames}
data=${PARTERRA_DATA:-../shared/data}
frames=${FRAMES:-4}
size=${SIZE:-640x512}
stores=${STORES:-n49 puget}
paths=${PATHS:-turn zoom flyover}
exe() { # BUILD: its parterra-render (the tools moved to tools/ later; either place)
  for f in "$1/tools/parterra-render" "$1/terrain/parterra-render"; do
    [ -x "$f" ] && { echo "$f"; return; }
  done
  echo "same-frames: no parterra-render in $1" >&2
  exit 2
}
tiler() {
  for f in "$1/tools/parterra-tile" "$1/data-tools/parterra-tile"; do
    [ -x "$f" ] && { echo "$f"; return; }
  done
  echo "same-frames: no parterra-tile in $1" >&2
  exit 2
}
old_render=$(exe "$old")
new_render=$(exe "$new")
tile=$(tiler "$new")
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$work"
[ -d "$work/n49.store" ] || "$tile" --quiet build "$data/srtm/N49W124.tif" "$data/srtm/N49W123.tif" -o "$work/n49.store"
[ -d "$work/puget.store" ] || "$tile" --quiet build "$data/puget_sound/ps_height_1k.png" --spacing 160 \
  --height-scale 0.1 -o "$work/puget.store"

# The flights: NAME RANKS ARGS...
cases=(
  "single 1 --mode single"
  "sf3 3 --mode sort-first"
  "sl2-serial 2 --mode sort-last --compositor serial"
  "sl2-ds 2 --mode sort-last --compositor direct-send"
  "sl2-bs 2 --mode sort-last --compositor binary-swap"
  "sl3-serial 3 --mode sort-last --compositor serial"
  "sl3-ds 3 --mode sort-last --compositor direct-send"
  "sl3-bs 3 --mode sort-last --compositor binary-swap"
  "sl5-serial 5 --mode sort-last --compositor serial"
  "sl5-ds 5 --mode sort-last --compositor direct-send"
  "sl5-bs 5 --mode sort-last --compositor binary-swap"
  "sl3-roi-auto 3 --mode sort-last --roi --codec auto"
  "sf3-colours 3 --mode sort-first --rank-colours"
  "sl3-colours 3 --mode sort-last --rank-colours"
)

fly() { # RENDER DIR RANKS ARGS...
  local render=$1 dir=$2 n=$3
  shift 3
  local launch=()
  [ "$n" -gt 1 ] && launch=(mpirun --oversubscribe --bind-to none -n "$n")
  "${launch[@]}" "$render" --frames "$frames" --size "$size" --threshold 1 --complete --every 1 -o "$dir" "$@" \
    >"$dir.log" 2>&1
}

# Compares two frame folders: 0 when every frame is byte-equal (or, failing
# that, pixel-equal), with the frame count in $count and the differing ones in $differ.
compare() {
  count=0
  differ=""
  local a
  for a in "$1"/frame-*.png; do
    [ -e "$a" ] || break
    count=$((count + 1))
    local b="$2/$(basename "$a")"
    if [ ! -e "$b" ]; then
      differ="$differ $(basename "$a")(missing)"
    elif ! cmp -s "$a" "$b"; then
      # The PNG bytes differ: are the pixels the same?
      if ! python3 - "$a" "$b" <<'EOF'; then
import sys, zlib, struct
def pixels(path):
    data = open(path, "rb").read()
    pos, idat, head = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"IHDR": head = data[pos + 8:pos + 8 + 13]
        if kind == b"IDAT": idat += data[pos + 8:pos + 8 + n]
        pos += 12 + n
    return head, zlib.decompress(idat)
sys.exit(0 if pixels(sys.argv[1]) == pixels(sys.argv[2]) else 1)
EOF
        differ="$differ $(basename "$a")"
      fi
    fi
  done
  local others
  others=$(find "$2" -maxdepth 1 -name 'frame-*.png' | wc -l)
  [ "$others" -eq "$count" ] || differ="$differ (frame counts $count against $others)"
  [ "$count" -gt 0 ] && [ -z "$differ" ]
}

total=0
bad=0
for store in $stores; do
  for path in $paths; do
    for c in "${cases[@]}"; do
      read -r name n args <<<"$c"
      d="$work/$store-$path-$name"
      rm -rf "$d.old" "$d.new"
      mkdir -p "$d.old" "$d.new"
      total=$((total + 1))
      # shellcheck disable=SC2086
      if ! fly "$old_render" "$d.old" "$n" "$work/$store.store" --path "$path" $args; then
        echo "$store $path $name: FAILED (old build; $d.old.log)"
        bad=$((bad + 1))
        continue
      fi
      # shellcheck disable=SC2086
      if ! fly "$new_render" "$d.new" "$n" "$work/$store.store" --path "$path" $args; then
        echo "$store $path $name: FAILED (new build; $d.new.log)"
        bad=$((bad + 1))
        continue
      fi
      if compare "$d.old" "$d.new"; then
        echo "$store $path $name: equal ($count frames)"
      else
        echo "$store $path $name: DIFFERENT:$differ"
        bad=$((bad + 1))
      fi
    done
  done
done
echo "same-frames: $((total - bad)) of $total flights equal frame for frame ($old_render against $new_render, $frames frames at $size)"
[ "$bad" -eq 0 ]
