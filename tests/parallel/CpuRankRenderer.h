#pragma once
// A RankRenderer on the CPU, for running the whole parallel frame in-process
// (InProcessCluster) without GL. It selects with the real LodSelector over a
// real store's tile table, and "draws" each tile as its screen rectangle
// (clipped to the window), one colour per tile, at one depth per tile
// (nearer tiles larger, reversed-Z), with a depth test that keeps the first
// of equal depths, as GL's GREATER does. A part of a tile (sort-last ranges
// that end inside it) draws its share of the rectangle's rows, so the parts
// of the ranks join into the whole tile. Frames composited from any
// decomposition therefore equal the one-rank frame pixel for pixel.

#include <parallel/render/RankRenderer.h>

#include <terrain/MeshCounts.h>

#include <algorithm>
#include <cstdint>
#include <functional>
#include <set>
#include <vector>

namespace parterra::test {

class CpuRankRenderer final : public parallel::RankRenderer {
public:
  static constexpr std::uint8_t kSky[4] = {120, 170, 230, 255};

  CpuRankRenderer(const terrain::TileTable& table, int width, int height, terrain::SelectionOptions options = {})
      : selection(options), selector_(table), width_(width), height_(height), rgba_(std::size_t(width) * height * 4, 0),
        depth_(std::size_t(width) * height, 0.0f), counts_(table.grid()) {}

  terrain::RenderingSet select(const terrain::Camera& camera) override {
    if (onSelect) {
      onSelect();
    }
    return selector_.select(camera, selection);
  }
  terrain::gl::PrepareStats prepare(const std::vector<terrain::RenderTile>& share) override {
    terrain::gl::PrepareStats p;
    for (const terrain::RenderTile& t : share) {
      p.uploads += held_.insert(t.key.code()).second ? 1 : 0;
    }
    return p;
  }
  std::string settle(const std::vector<terrain::RenderTile>& share) override {
    if (onSettle) {
      onSettle();
    }
    prepare(share);
    return ""; // every tile is held at once
  }
  void clear(const terrain::ScreenRect& window) override {
    const terrain::ScreenRect w = terrain::intersect(window, {0, 0, width_, height_});
    for (int y = w.y0; y < w.y1; ++y) {
      for (int x = w.x0; x < w.x1; ++x) {
        const std::size_t i = std::size_t(y) * width_ + x;
        std::copy_n(kSky, 4, &rgba_[i * 4]);
        depth_[i] = 0.0f;
      }
    }
  }
  terrain::gl::DrawStats draw(const terrain::Camera&, const std::vector<terrain::RenderTile>& share,
                              const terrain::ScreenRect& window, const parallel::DrawRequest& request) override {
    terrain::gl::DrawStats d;
    if (request.measureFill) {
      d.fragments = 0;
    }
    const terrain::ScreenRect w = terrain::intersect(window, {0, 0, width_, height_});
    for (std::size_t k = 0; k < share.size(); ++k) {
      const terrain::RenderTile& t = share[k];
      const terrain::ScreenRect r = terrain::intersect(t.rect, w);
      // The part's rows of the whole rectangle (clipped afterwards, so parts join).
      const std::int64_t rows = std::int64_t(t.rect.y1) - t.rect.y0;
      const int y0 = std::max(r.y0, int(t.rect.y0 + t.part.first(rows)));
      const int y1 = std::min(r.y1, int(t.rect.y0 + t.part.last(rows)));
      const std::uint64_t c = t.key.code() * 0x9e3779b97f4a7c15ull;
      const std::uint8_t colour[4] = {std::uint8_t(c >> 56), std::uint8_t(c >> 48), std::uint8_t(c >> 40), 255};
      const float z = float(1.0 / (1.0 + t.distance * 1e-3));
      std::uint32_t passed = 0;
      for (int y = y0; y < y1; ++y) {
        for (int x = r.x0; x < r.x1; ++x) {
          const std::size_t i = std::size_t(y) * width_ + x;
          if (z > depth_[i]) {
            depth_[i] = z;
            std::copy_n(colour, 4, &rgba_[i * 4]);
            if (request.tint >= 0) {
              rgba_[i * 4 + 2] = std::uint8_t(request.tint * 40); // the rank's colour in blue
            }
            ++passed;
          }
        }
      }
      d.triangles += t.part.last(t.triangles) - t.part.first(t.triangles);
      d.tiles += 1;
      if (request.measureFill) {
        d.fragments += passed;
        d.tileFragments.emplace_back(k, passed);
      }
    }
    return d;
  }
  std::vector<std::uint8_t> occupancy(const terrain::ScreenRect& rect, int block) override {
    const int bx = (rect.x1 - rect.x0 + block - 1) / block, by = (rect.y1 - rect.y0 + block - 1) / block;
    std::vector<std::uint8_t> mask(std::size_t(bx) * by, 0);
    for (int y = rect.y0; y < rect.y1; ++y) {
      for (int x = rect.x0; x < rect.x1; ++x) {
        if (depth_[std::size_t(y) * width_ + x] > 0) {
          mask[std::size_t((y - rect.y0) / block) * bx + (x - rect.x0) / block] = 1;
        }
      }
    }
    return mask;
  }
  terrain::Image readBack(const terrain::ScreenRect& rect, bool depth) override {
    terrain::Image im;
    im.width = rect.x1 - rect.x0;
    im.height = rect.y1 - rect.y0;
    for (int y = rect.y0; y < rect.y1; ++y) {
      const std::size_t row = std::size_t(y) * width_;
      im.rgba.insert(im.rgba.end(), rgba_.begin() + std::ptrdiff_t((row + rect.x0) * 4),
                     rgba_.begin() + std::ptrdiff_t((row + rect.x1) * 4));
      if (depth) {
        im.depth.insert(im.depth.end(), depth_.begin() + std::ptrdiff_t(row + rect.x0),
                        depth_.begin() + std::ptrdiff_t(row + rect.x1));
      }
    }
    return im;
  }
  std::string fatalError() override { return fatal; }
  void cacheCountsInto(terrain::FrameStats& stats) override { stats.gpuBytes = held_.size(); }
  parallel::Holdings holdings() const override {
    return parallel::Holdings{std::int64_t(held_.size()), std::int64_t(held_.size()), held_.size(),
                              held_.size() * 1000};
  }
  std::vector<std::uint64_t> heldTiles() const override { return {held_.begin(), held_.end()}; }
  terrain::MeshCounts& meshCounts() override { return counts_; }
  const terrain::TileTable& table() const override { return selector_.table(); }
  const terrain::TileStore* store() const override { return nullptr; }

  terrain::SelectionOptions selection;      // what select() selects with
  std::function<void()> onSelect, onSettle; // called on every select() and settle()
  std::string fatal;                        // set: every frame's upload fails with it

private:
  terrain::LodSelector selector_;
  int width_, height_;
  std::vector<std::uint8_t> rgba_;
  std::vector<float> depth_;
  std::set<std::uint64_t> held_;
  terrain::MeshCounts counts_;
};

} // namespace parterra::test
