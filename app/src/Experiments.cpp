#include <app/Experiments.h>

#include <terrain/FrameStats.h>
#include <terrain/Process.h>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace app {

using terrain::median;

void selectOnly(const terrain::TileStore& store, const std::string& storeName, const terrain::CameraPath& path,
                const RunConfig& config, const terrain::SelectionOptions& selection, std::FILE* out) {
  const int frames = config.frames, width = config.width, height = config.height;
  const double threshold = config.threshold;
  const terrain::LodSelector selector(terrain::TileTable::fromStore(store));
  std::vector<double> triangles, tiles, errors;
  const int levels = store.manifest().levels;
  std::vector<std::vector<double>> levelTriangles(static_cast<std::size_t>(levels));
  std::vector<double> dataLimited; // share of the triangles in leaf tiles whose cells span over a pixel
  const double leafSpacing = store.manifest().levelStats.back().spacing;
  for (int f = 0; f < frames; ++f) {
    const terrain::Camera camera = path.at(frames > 1 ? double(f) / (frames - 1) : 0.0, width, height);
    const auto set = selector.select(camera, selection);
    double limited = 0;
    for (const auto& t : set.tiles) {
      if (t.key.level == levels - 1 && leafSpacing * camera.pixelsPerMetre(t.distance) > 1.0) {
        limited += double(t.triangles);
      }
    }
    dataLimited.push_back(set.triangles > 0 ? limited / double(set.triangles) : 0.0);
    triangles.push_back(double(set.triangles));
    tiles.push_back(double(set.tiles.size()));
    errors.push_back(set.maxScreenError);
    std::vector<double> perLevel(static_cast<std::size_t>(levels), 0.0);
    for (const auto& t : set.tiles) {
      perLevel[static_cast<std::size_t>(t.key.level)] += double(t.triangles);
    }
    for (int l = 0; l < levels; ++l) {
      levelTriangles[static_cast<std::size_t>(l)].push_back(perLevel[static_cast<std::size_t>(l)]);
    }
  }
  std::fprintf(out,
               "%s: %dx%d samples, %s path, %d frames at %dx%d, %.2f px: median %.0f triangles, %.0f tiles, "
               "max screen error %.2f px\n",
               storeName.c_str(), store.manifest().width, store.manifest().height, config.path.c_str(), frames, width,
               height, threshold, median(triangles), median(tiles), *std::max_element(errors.begin(), errors.end()));
  std::fprintf(out,
               "median share of triangles where the data is coarser than the screen (leaf cells over 1 px): "
               "%.0f %%\n",
               100.0 * median(dataLimited));
  std::fprintf(out, "median triangles per level (spacing):");
  for (int l = 0; l < levels; ++l) {
    std::fprintf(out, " L%d (%.1f m) %.0f", l, store.manifest().levelStats[static_cast<std::size_t>(l)].spacing,
                 median(levelTriangles[static_cast<std::size_t>(l)]));
  }
  std::fprintf(out, "\n");
}

terrain::Result<void> speedAgainstError(terrain::gl::TerrainRenderer& renderer, const terrain::CameraPath& path,
                                        const RunConfig& config, terrain::gl::RenderOptions options,
                                        const std::vector<double>& thresholds, const std::string& outDir,
                                        std::FILE* out) {
  const int frames = config.frames, width = config.width, height = config.height;
  // Both files are written whole, checked and renamed into place at the end.
  const std::string statsPath = outDir + "/stats.jsonl";
  std::ostringstream statsFile;
  // Everything resident: the comparison measures drawing, not loading.
  options.gpuBudgetBytes = std::max<std::uint64_t>(options.gpuBudgetBytes, 8ull << 30);
  struct Row {
    double threshold;
    std::vector<double> ms, triangles, rmse, psnr;
  };
  std::vector<Row> rows;
  rows.push_back({0.0, {}, {}, {}, {}}); // the full-resolution reference
  for (const double t : thresholds) {
    rows.push_back({t, {}, {}, {}, {}});
  }
  for (int f = 0; f < frames; ++f) {
    const double t = frames > 1 ? double(f) / (frames - 1) : 0.0;
    const terrain::Camera camera = path.at(t, width, height);
    terrain::gl::Image reference;
    for (std::size_t r = 0; r < rows.size(); ++r) {
      terrain::gl::RenderOptions o = options;
      o.selection.pixelThreshold = rows[r].threshold;
      o.adaptiveMeshes = o.adaptiveMeshes && rows[r].threshold > 0; // the reference: every cell of every leaf
      terrain::gl::Image image;
      renderer.renderComplete(camera, o, nullptr);
      const auto s = renderer.render(camera, o, &image); // all resident: a pure drawing frame
      rows[r].ms.push_back(s.selectMs + s.drawMs + s.readbackMs);
      rows[r].triangles.push_back(double(s.triangles));
      if (r == 0) {
        reference = image;
      }
      const terrain::ImageError e = terrain::imageError(image, reference);
      const double rmse = e.rmse, psnr = e.psnr;
      rows[r].rmse.push_back(rmse);
      rows[r].psnr.push_back(psnr);
      statsFile << "{\"threshold\":" << rows[r].threshold << ",\"path_frame\":" << f << ",\"stats\":" << s.json()
                << ",\"rmse\":" << rmse << ",\"psnr\":" << psnr << "}\n";
    }
    std::fprintf(stderr, "  frame %d/%d compared\n", f + 1, frames);
  }
  const std::string csvPath = outDir + "/speed-vs-error.csv";
  std::ostringstream csv;
  csv << "threshold_px,median_frame_ms,median_triangles,mean_rmse,psnr_db\n";
  std::fprintf(out, "| threshold (px) | median frame (ms) | median triangles | RMSE (8-bit) | PSNR (dB) |\n");
  std::fprintf(out, "|---|---|---|---|---|\n");
  auto mean = [](const std::vector<double>& v) {
    double sum = 0;
    for (double x : v) {
      sum += x;
    }
    return v.empty() ? 0.0 : sum / double(v.size());
  };
  for (const Row& r : rows) {
    // PSNR of the mean squared error over all frames.
    double mse = 0;
    for (const double e : r.rmse) {
      mse += e * e / double(r.rmse.size());
    }
    const double psnr = mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
    csv << r.threshold << "," << median(r.ms) << "," << median(r.triangles) << "," << mean(r.rmse) << "," << psnr
        << "\n";
    std::fprintf(out, "| %s | %.1f | %.0f | %.2f | %s |\n",
                 r.threshold == 0 ? "full resolution (reference)" : std::to_string(r.threshold).substr(0, 4).c_str(),
                 median(r.ms), median(r.triangles), mean(r.rmse),
                 r.threshold == 0 ? "-" : std::to_string(psnr).substr(0, 5).c_str());
  }
  for (const auto& [file, text] : {std::pair{statsPath, statsFile.str()}, std::pair{csvPath, csv.str()}}) {
    if (auto written = terrain::writeFileAtomically(file, text); !written) {
      return terrain::fail(written.error());
    }
  }
  std::fprintf(out,
               "(%s path, %d frames at %dx%d; frame = select + draw + read-back with every tile resident; "
               "table in %s)\n",
               config.path.c_str(), frames, width, height, csvPath.c_str());
  return {};
}

} // namespace app
