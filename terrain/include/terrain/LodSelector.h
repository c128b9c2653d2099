#pragma once
// LOD selection and view-frustum culling (pure code: no GL, no I/O).
//
// select() walks the quadtree from the root: tiles whose bounding box lies
// outside the frustum are culled; a visible tile is refined while its
// screen-space error exceeds the pixel threshold. The screen-space error is
// the geometric error, a vertical deviation, projected at the tile's distance
// for the viewport height and field of view, times the sine of the largest
// angle between a view ray into the tile's box and the local vertical: seen
// from above, a vertical error moves the surface along the ray, not across
// the screen (the view dependence of ROAM's projected "wedgie" thickness).
// It is taken per quadrant, each quadrant's error in its child's box, over
// the quadrants in the frustum, so a tile whose nearest part is smooth, or
// whose roughest part is far or out of view, is not refined for it. It is a
// bound: no visible point of the tile shows a larger error. Tiles are
// refined largest error first, so the triangle and memory budgets cap the
// selection where it matters least. A tile is only replaced by its children
// when all its visible children are resident; otherwise the tile itself is
// drawn and the children go on the fetch list. So the rendering set covers
// the visible terrain exactly once and never waits for the disk.
//
// A LodSelector is immutable after construction; select() may be called from
// any thread.

#include <terrain/Camera.h>
#include <terrain/TileGrid.h>

#include <array>
#include <cstdint>
#include <functional>
#include <vector>

namespace terrain {

class MeshCounts;
class TileStore;

// What selection needs to know of one tile.
struct TileInfo {
  Box bounds;      // metric frame, from the stored min/max heights
  float error = 0; // geometric error (largest vertical deviation), metres
  // The same over the area of child q, metres (unknown: the tile's error).
  static constexpr double kUnknown = 1e300;
  std::array<double, 4> quadrantError{kUnknown, kUnknown, kUnknown, kUnknown};
  float verticalTilt = 0;     // radians between the frame's z axis and the local vertical (geographic)
  std::int64_t triangles = 0; // what drawing it costs, skirts included
  std::uint64_t bytes = 0;    // its GPU footprint (vertices)
  bool exists = false;
};

// The sine of the largest angle between a ray from `eye` into the tile's box and
// the local vertical (1 when the eye is within the tile's height range).
double verticalErrorFactor(const TileInfo& info, const glm::dvec3& eye);

// Bounding boxes and costs of every tile of a store. Immutable after construction.
class TileTable {
public:
  // For the memory budget, a tile's GPU bytes: `bytesPerVertex` for each of
  // its vertices (grid and skirt ring) and `bytesPerSample` more for each
  // grid sample (indices are shared). The defaults are TerrainRenderer's: a
  // float position, and an RGBA8 colour texel (gl/Shading.h).
  static TileTable fromStore(const TileStore& store, std::uint64_t bytesPerVertex = 12,
                             std::uint64_t bytesPerSample = 4);
  TileTable(TileGrid grid, std::vector<std::vector<TileInfo>> levels);

  const TileGrid& grid() const { return grid_; }
  const TileInfo& at(const TileKey& k) const {
    return levels_[k.level][std::size_t(k.y) * grid_.tilesX(k.level) + k.x];
  }
  bool contains(const TileKey& k) const { return grid_.contains(k) && at(k).exists; }

private:
  TileGrid grid_;
  std::vector<std::vector<TileInfo>> levels_;
};

// What select() refines to: the pixel threshold, and the budgets that stop refining.
struct SelectionOptions {
  double pixelThreshold = 1.0;     // largest screen-space error allowed, pixels
  std::int64_t triangleBudget = 0; // 0: no limit
  std::uint64_t memoryBudget = 0;  // bytes of the selected tiles, 0: no limit
};

// One tile of a rendering set: what it draws, where it falls on screen, and how far
// its mesh may be simplified.
struct RenderTile {
  TileKey key;
  std::int64_t triangles = 0; // what it draws: its full grid, or its adaptive mesh at `tolerance`
  ScreenRect rect;            // the bounding rectangle of its footprint (Frustum::footprint)
  double area = 0;            // pixels of the viewport its bounding box covers (Frustum::footprint)
  double screenError = 0;     // pixels
  double distance = 0;        // metres from the camera to the box
  // Metres of vertical simplification its mesh may add (Rtin.h) with every
  // point in view still within the pixel threshold: the threshold's slack
  // over the tile's own error, quadrant by quadrant. 0 for a tile drawn over
  // the threshold (a stand-in, or a budget's stop).
  double tolerance = 0;
  // The run of its triangles drawn, [begin, end) of `of` equal parts of
  // their order: all of them, or a sort-last rank's share of a tile split
  // between ranks (the ranks' parts are disjoint and cover the tile, and
  // depth compositing joins them).
  struct Part {
    int begin = 0, end = 1, of = 1;
    bool whole() const { return begin <= 0 && end >= of; }
    double share() const { return of > 0 ? double(end - begin) / of : 1.0; }
    // The first of `count` items (triangles, rows) in the part, and the one after its last.
    std::int64_t first(std::int64_t count) const { return of > 0 ? count * begin / of : 0; }
    std::int64_t last(std::int64_t count) const { return of > 0 ? count * end / of : count; }
  } part;
};

// The pixels of `t`'s footprint within `window`: its area times the share
// of its rectangle the window holds (as the balancers spread a tile's fill
// over its columns).
double footprintWithin(const RenderTile& t, const ScreenRect& window);

// A tile the selection wants but cannot draw yet, for the pool's loaders.
struct FetchRequest {
  TileKey key;
  double priority = 0; // larger first: the screen-space error it would remove
};

// What select() gives for one view: the tiles to draw, those to fetch, and totals.
struct RenderingSet {
  std::vector<RenderTile> tiles;   // spatially coherent (Z) order; disjoint, covering the visible terrain
  std::vector<FetchRequest> fetch; // wanted but not resident, by priority
  std::int64_t triangles = 0;
  std::uint64_t bytes = 0;
  double maxScreenError = 0;      // over the drawn tiles, pixels
  std::vector<int> tilesPerLevel; // drawn tiles per level
  bool budgetLimited = false;     // a budget stopped a refinement
};

class LodSelector {
public:
  explicit LodSelector(TileTable table);
  const TileTable& table() const { return table_; }

  // `resident(key)`: whether a tile can be drawn now (empty: all are).
  // `meshes`: what the tiles' adaptive meshes draw (null: full grids); it
  // sets each drawn tile's triangles (RenderTile::triangles, the set's
  // total) at the tile's tolerance. The triangle budget counts full grids
  // either way, so that ranks whose tables differ select the same set.
  RenderingSet select(const Camera& camera, const SelectionOptions& options,
                      const std::function<bool(const TileKey&)>& resident = {},
                      const MeshCounts* meshes = nullptr) const;
  // Screen-space error of tile `k` seen by `camera`, pixels.
  double screenError(const Camera& camera, const TileKey& k) const;

private:
  // A tile as the frustum sees it: its screen-space error, and which of its
  // children (bit q for child q) have a box in view.
  struct View {
    double screenError = 0;
    unsigned childrenInView = 0;
  };
  View view(const Camera& camera, const Frustum& frustum, const TileKey& k) const;
  double tolerance(const Camera& camera, const Frustum& frustum, const TileKey& k, double threshold) const;
  TileTable table_;
};

} // namespace terrain
