#!/usr/bin/env bash
# The install and the Debian package: cmake --install into a temporary
# prefix, the out-of-tree example (examples/select-set, find_package(parterra))
# built against it and run; cpack -G DEB, its dependencies resolved by apt
# (simulated), the package unpacked with dpkg -x and its tools run from
# there (synth, build, render, export-mesh) and its man pages present.
#   usage: .ci/package.sh [BUILD_DIR]   (default build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=$(cd "${1:-build}" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
step() { echo "== package: $*"; }

step "cmake --install, and the example against the prefix"
cmake --install "$build" --prefix "$work/prefix" >"$work/install.log"
cmake -S examples/select-set -B "$work/example" -G Ninja -DCMAKE_PREFIX_PATH="$work/prefix" >"$work/example.log"
cmake --build "$work/example" >>"$work/example.log"
"$work/prefix/bin/parterra-tile" -q synth --size 513 "$work/synth.tif" >/dev/null
"$work/prefix/bin/parterra-tile" -q build "$work/synth.tif" -o "$work/synth.store" >/dev/null
"$work/example/select-set" "$work/synth.store" turn 0.5 | tail -1 | grep -E '^[1-9][0-9]* tiles, [1-9][0-9]* triangles'

step "cpack -G DEB"
(cd "$build" && cpack -G DEB -B "$work/cpack" >"$work/cpack.log")
deb=$(ls "$work"/cpack/parterra_*_amd64.deb)
apt-get install --simulate "$deb" >"$work/apt.log" 2>&1 || { cat "$work/apt.log"; exit 1; }
grep -q "^Inst parterra " "$work/apt.log" || { cat "$work/apt.log"; exit 1; }
dpkg -x "$deb" "$work/root"
bin=$work/root/usr/bin
"$bin/parterra-tile" --version
"$bin/parterra-tile" -q synth --size 513 "$work/deb.tif" >/dev/null
"$bin/parterra-tile" -q build "$work/deb.tif" -o "$work/deb.store" >/dev/null
"$bin/parterra-render" "$work/deb.store" --frames 2 --size 160x128 -o "$work/frames" 2>/dev/null | tail -1
"$bin/parterra-tile" -q export-mesh "$work/deb.store" "$work/deb.glb" --error 5
test -s "$work/frames/frame-0001.png"
test -s "$work/deb.glb"
for tool in parterra-tile parterra-render parterra-view parterra-predict; do
  test -s "$work/root/usr/share/man/man1/$tool.1"
done
test -s "$work/root/usr/lib/cmake/parterra/parterraConfig.cmake"
step "$(basename "$deb"): $(du -h "$deb" | cut -f1), installs, unpacks and runs"
