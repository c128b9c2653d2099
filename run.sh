#!/usr/bin/env bash
# parterra's main job on the embedded default terrain: make a procedural DEM
# through GDAL, tile it into a quadtree LOD store (summary, verify, relief
# overview), fly the Turn path over it offscreen (OSMesa), and leave the
# frames, an MP4 of them, the per-frame statistics and the speed-against-error
# table and plot in one folder, whose path it prints; then flies the same
# Turn on 2 MPI ranks in sort-first and sort-last (also with region of
# interest and the automatic codec) and prints frames per second (wall and
# virtual cluster) and the image difference against 1 rank.
#   PARTERRA_OUT (out/run)  PARTERRA_SIZE (4097)  PARTERRA_FRAMES (48)
set -euo pipefail
cd "$(dirname "$0")"
. .ci/setup.sh
parterra_setup default parterra-tile parterra-render

out=${PARTERRA_OUT:-out/run}
size=${PARTERRA_SIZE:-4097}
frames=${PARTERRA_FRAMES:-48}
mkdir -p "$out"
tile=build/tools/parterra-tile
render=build/tools/parterra-render

dem="$out/default-dem-$size.tif"
[ -f "$dem" ] || "$tile" synth --size "$size" --seed 1 "$dem"
"$tile" build "$dem" -o "$out/default.store" --force
"$tile" info "$out/default.store"
"$tile" verify "$out/default.store"
"$tile" relief --force "$out/default.store" "$out/default-relief.png"

echo "== Turn path, $frames frames at 1280x1024, 1 px"
rm -rf "$out/turn"
"$render" "$out/default.store" --path turn --frames "$frames" --size 1280x1024 --threshold 1 -o "$out/turn"
ffmpeg -loglevel error -y -framerate 12 -i "$out/turn/frame-%04d.png" -c:v libx264 -pix_fmt yuv420p "$out/turn.mp4"
echo "wrote $out/turn.mp4"

echo "== Speed against error (Turn path, 4 frames)"
"$render" "$out/default.store" --path turn --frames 4 --size 1280x1024 --thresholds 0.5,1,2,4,8 \
  -o "$out/speed-vs-error" | tee "$out/speed-vs-error.md"
/usr/bin/python3 scenarios/plot-speed-error.py "$out/speed-vs-error/speed-vs-error.csv" "$out/speed-vs-error.png"

# The product's heart: the same Turn on 2 MPI ranks, sort-first (vertical
# strips) and sort-last (data ranges over the rendering set, depth
# compositing), against one rank; tiles resident so the frames compare.
pframes=${PARTERRA_PARALLEL_FRAMES:-12}
echo "== Turn on 1 and 2 ranks, $pframes frames at 1280x1024, 1 px, tiles resident"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
rm -rf "$out/parallel"
"$render" "$out/default.store" --path turn --frames "$pframes" --size 1280x1024 --threshold 1 --complete \
  -o "$out/parallel/1-rank"
# One rank through the parallel loop too: its virtual time (a one-core node)
# is the baseline the 2-rank virtual times compare with.
mpirun --bind-to none -n 1 "$render" "$out/default.store" --mode sort-first --path turn --frames "$pframes" \
  --size 1280x1024 --threshold 1 --complete -o "$out/parallel/1-rank.loop" --compare-to "$out/parallel/1-rank"
for config in 2-rank.sort-first 2-rank.sort-last.ds 2-rank.sort-last.ds.roi.auto; do
  mpirun --bind-to none -n 2 "$render" "$out/default.store" --config "configs/$config.toml" --path turn --frames "$pframes" \
    --size 1280x1024 --threshold 1 --complete -o "$out/parallel/$config" --compare-to "$out/parallel/1-rank"
done
/usr/bin/python3 scenarios/parallel-table.py "$out/parallel/1-rank" "1 rank, parallel loop=$out/parallel/1-rank.loop" \
  "sort-first=$out/parallel/2-rank.sort-first" \
  "sort-last, direct send=$out/parallel/2-rank.sort-last.ds" \
  "sort-last, direct send, ROI, codec auto=$out/parallel/2-rank.sort-last.ds.roi.auto" | tee "$out/parallel.md"
echo "parterra: output in $(cd "$out" && pwd)"
