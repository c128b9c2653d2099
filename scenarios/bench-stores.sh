# Sourced by the bench scripts: the tools (PARTERRA_TILE, PARTERRA_RENDER to
# bench another build), MPI as root, and the N49 and
# Puget Sound stores under WORK, tiled once.
#   usage: . scenarios/bench-stores.sh WORK DATA
tile=${PARTERRA_TILE:-build/tools/parterra-tile}
render=${PARTERRA_RENDER:-build/tools/parterra-render}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mkdir -p "$1"
[ -d "$1/n49.store" ] || "$tile" --quiet build "$2/srtm/N49W124.tif" "$2/srtm/N49W123.tif" -o "$1/n49.store"
[ -d "$1/puget.store" ] || "$tile" --quiet build "$2/puget_sound/ps_height_1k.png" --spacing 160 \
  --height-scale 0.1 -o "$1/puget.store"
