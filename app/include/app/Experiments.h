#pragma once
// The experiments parterra-render runs besides flights, as library
// functions: each prints its table to `out` and writes its files whole
// (renamed into place when complete).
//
//   selectOnly         LOD selection along the path with every tile
//                      resident, no drawing: triangles, tiles and screen
//                      error per frame, the share of triangles where the
//                      data is coarser than the screen, triangles per level;
//   speedAgainstError  every frame at each pixel threshold and at full
//                      resolution (the reference, every cell of every leaf),
//                      all tiles resident: frame time, triangles and image
//                      error (RMSE, PSNR) per threshold, stats.jsonl and
//                      speed-vs-error.csv in `outDir`.

#include <app/RunConfig.h>

#include <terrain/CameraPath.h>
#include <terrain/Result.h>
#include <terrain/TileStore.h>
#include <terrain/gl/TerrainRenderer.h>

#include <cstdio>
#include <string>
#include <vector>

namespace app {

void selectOnly(const terrain::TileStore& store, const std::string& storeName, const terrain::CameraPath& path,
                const RunConfig& config, const terrain::SelectionOptions& selection, std::FILE* out);

terrain::Result<void> speedAgainstError(terrain::gl::TerrainRenderer& renderer, const terrain::CameraPath& path,
                                        const RunConfig& config, terrain::gl::RenderOptions options,
                                        const std::vector<double>& thresholds, const std::string& outDir,
                                        std::FILE* out);

} // namespace app
