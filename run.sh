#!/usr/bin/env bash
# parterra's main job on the embedded default terrain: make a procedural DEM
# through GDAL, tile it into a quadtree LOD store, print the store summary,
# verify it and write a shaded-relief overview. Prints the output folder.
set -euo pipefail
cd "$(dirname "$0")"
. .ci/setup.sh
parterra_setup default parterra-tile

out=${PARTERRA_OUT:-out/run}
size=${PARTERRA_SIZE:-4097}
mkdir -p "$out"
tile=build/data-tools/parterra-tile

dem="$out/default-dem-$size.tif"
[ -f "$dem" ] || "$tile" synth --size "$size" --seed 1 "$dem"
"$tile" build "$dem" -o "$out/default.store" --force
"$tile" info "$out/default.store"
"$tile" verify "$out/default.store"
"$tile" relief "$out/default.store" "$out/default-relief.png"
echo "parterra: output in $(cd "$out" && pwd)"
