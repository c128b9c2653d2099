#!/usr/bin/env bash
# Void-filling benchmark: the tiler's wall time on a synth DEM of SIZE^2
# samples with a no-data tag and no voids, the same DEM with a VOID^2 hole
# in its middle, and a raster holding one valid sample. Reports medians of
# REPS runs and each case's ratio to the void-free one, in the same run.
#
#   scenarios/bench-void-fill.sh                 SIZE=4097 VOID=2000 REPS=3
#   PARTERRA_TILE=/tmp/bin/parterra-tile WORK=/tmp/parterra-voids scenarios/bench-void-fill.sh
set -euo pipefail
cd "$(dirname "$0")/.."
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
work=${WORK:-/tmp/parterra-voids}
size=${SIZE:-4097}
hole=${VOID:-2000}
reps=${REPS:-3}
limit=${LIMIT:-600} # seconds a run may take before it counts as a hang
[ -x "$tile" ] || { echo "bench-void-fill: $tile not built (run ./run.sh or cmake --build build)" >&2; exit 1; }
command -v gdal_rasterize >/dev/null || { echo "bench-void-fill: needs gdal-bin (gdal_rasterize, gdal_create)" >&2; exit 1; }
mkdir -p "$work"

median() { sort -g | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }
# Runs the tiler on $1 under GNU time; prints "seconds peak_kib filled".
measure() {
  local rc=0
  timeout "$limit" /usr/bin/time -f "%e %M" -o "$work/time.txt" \
    "$tile" build "$1" -o "$work/bench.store" --force >"$work/stdout.txt" 2>"$work/stderr.txt" || rc=$?
  if [ "$rc" -ne 0 ]; then
    echo "bench-void-fill: $1: exit $rc (124: over LIMIT=$limit s)" >&2
    tail -3 "$work/stderr.txt" >&2
    exit 1
  fi
  local filled
  filled=$("$tile" info --json "$work/bench.store" | sed -n 's/^ *"filled_voids": \([0-9]*\),*$/\1/p')
  echo "$(cat "$work/time.txt") ${filled:-?}"
}

# Shapes to burn, as WKT in CSV: no CRS, so gdal_rasterize takes them in the
# raster's own metres (GeoJSON would be read as longitudes and latitudes).
spacing=30
extent=$((size * spacing))
dem="$work/dem-$size.tif"
if [ ! -f "$dem" ]; then
  "$tile" --quiet synth --size "$size" --seed 1 --spacing $spacing "$work/synth.tif" --force
  gdal_translate -q -a_nodata -32768 "$work/synth.tif" "$dem"
  rm -f "$work/synth.tif"
fi
holed="$work/hole-$size-$hole.tif"
if [ ! -f "$holed" ]; then
  cp "$dem" "$holed"
  read -r ox oy < <(gdalinfo "$dem" | sed -n 's/^Origin = (\([-0-9.e+]*\),\([-0-9.e+]*\))$/\1 \2/p')
  awk -v ox="$ox" -v oy="$oy" -v n="$size" -v v="$hole" -v s=$spacing 'BEGIN {
    a = int((n - v) / 2); x0 = ox + a * s; x1 = x0 + v * s; y0 = oy - a * s; y1 = y0 - v * s
    printf "id,WKT\n1,\"POLYGON((%f %f,%f %f,%f %f,%f %f,%f %f))\"\n", x0, y0, x1, y0, x1, y1, x0, y1, x0, y0 }' >"$work/hole.csv"
  gdal_rasterize -q -burn -32768 "$work/hole.csv" "$holed" 2>/dev/null
fi
single="$work/single-$size.tif"
if [ ! -f "$single" ]; then
  read -r srs < <(gdalsrsinfo -o epsg "$dem" 2>/dev/null | grep -o 'EPSG:[0-9]*' | head -1 || true)
  gdal_create -q -of GTiff -outsize "$size" "$size" -bands 1 -ot Int16 -burn -32768 -a_nodata -32768 \
    -a_srs "${srs:-EPSG:32610}" -a_ullr 500000 $((5000000 + extent)) $((500000 + extent)) 5000000 "$single"
  awk -v e="$extent" -v s=$spacing 'BEGIN {
    printf "id,WKT\n1,\"POINT(%f %f)\"\n", 500000 + int(e / 3 / s) * s + s / 2, 5000000 + int(e / 3 / s) * s + s / 2 }' >"$work/point.csv"
  gdal_rasterize -q -burn 1234 "$work/point.csv" "$single" 2>/dev/null
fi

printf '%-22s %10s %9s %9s %14s %8s\n' case samples tiler_s peak_MiB filled_voids ratio
base=""
for c in "void-free:$dem" "hole-${hole}^2:$holed" "one-valid-sample:$single"; do
  name=${c%%:*}; file=${c#*:}
  times=(); peak=0; filled=?
  for ((r = 0; r < reps; r++)); do
    read -r t m f < <(measure "$file")
    times+=("$t"); filled=$f
    [ "$m" -gt "$peak" ] && peak=$m
  done
  t=$(printf '%s\n' "${times[@]}" | median)
  [ -n "$base" ] || base=$t
  awk -v c="$name" -v n="$size" -v t="$t" -v p="$peak" -v f="$filled" -v b="$base" 'BEGIN {
    printf "%-22s %10d %9.2f %9.1f %14s %8.2f\n", c, n * n, t, p / 1024, f, t / b }'
done
echo "(medians of $reps runs; peak = largest of them; ratio = case / void-free; default --memory and --void-radius)"
rm -rf "$work/bench.store" "$work/time.txt" "$work/stdout.txt" "$work/stderr.txt"
