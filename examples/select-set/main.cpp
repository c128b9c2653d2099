// select-set STORE [PATH [T [THRESHOLD]]]: the rendering set of a camera on
// PATH (turn, zoom, flyover or a keyframe file) at T in [0, 1], at
// 1280x1024 and a pixel threshold, one line per tile.
#include <terrain/CameraPath.h>
#include <terrain/LodSelector.h>
#include <terrain/TileStore.h>

#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: select-set STORE [PATH [T [THRESHOLD]]]\n");
    return 2;
  }
  auto store = terrain::TileStore::open(argv[1]);
  if (!store) {
    std::fprintf(stderr, "select-set: error: %s\n", store.error().c_str());
    return 1;
  }
  const std::string pathName = argc > 2 ? argv[2] : "turn";
  auto path = terrain::CameraPath::load(pathName, store->manifest(),
                                        [&](double col, double row) { return store->heightAt(col, row); });
  if (!path) {
    std::fprintf(stderr, "select-set: error: %s\n", path.error().c_str());
    return 1;
  }
  const double t = argc > 3 ? std::atof(argv[3]) : 0.0;
  terrain::SelectionOptions options;
  options.pixelThreshold = argc > 4 ? std::atof(argv[4]) : 1.0;
  const terrain::LodSelector selector(terrain::TileTable::fromStore(*store));
  const terrain::RenderingSet set = selector.select(path->at(t, 1280, 1024), options);
  long long triangles = 0;
  for (const terrain::RenderTile& tile : set.tiles) {
    std::printf("%s %lld triangles, %.2f px error, %.0f m away\n", tile.key.str().c_str(),
                static_cast<long long>(tile.triangles), tile.screenError, tile.distance);
    triangles += tile.triangles;
  }
  std::printf("%zu tiles, %lld triangles at %.2f px\n", set.tiles.size(), triangles, options.pixelThreshold);
  return 0;
}
