#include <terrain/GeoFrame.h>
#include <terrain/LodSelector.h>
#include <terrain/MeshCounts.h>
#include <terrain/TileStore.h>

#include <algorithm>
#include <cmath>
#include <queue>

namespace terrain {

namespace {

constexpr double kEarthRadius = 6.371e6;
constexpr double kMeridianRadiusAtEquator = 6.3354e6; // WGS 84: a (1 - e^2)

// Key of the tile's north-west leaf sample on the Z-order curve: sorting by it
// orders disjoint tiles of mixed levels spatially.
std::uint64_t leafMorton(const TileGrid& g, const TileKey& k) {
  const int shift = g.leafLevel() - k.level;
  return mortonCode(static_cast<std::uint32_t>(k.x) << shift, static_cast<std::uint32_t>(k.y) << shift);
}

} // namespace

TileTable::TileTable(TileGrid grid, std::vector<std::vector<TileInfo>> levels)
    : grid_(grid), levels_(std::move(levels)) {}

TileTable TileTable::fromStore(const TileStore& store, std::uint64_t bytesPerVertex, std::uint64_t bytesPerSample) {
  const TileGrid& g = store.grid();
  const GeoFrame frame(store.manifest());
  std::vector<std::vector<TileInfo>> levels(g.levels);
  for (int l = 0; l < g.levels; ++l) {
    levels[l].resize(std::size_t(g.tilesX(l)) * g.tilesY(l));
  }
  for (const TileEntry& e : store.entries()) {
    TileInfo& info = levels[e.key.level][std::size_t(e.key.y) * g.tilesX(e.key.level) + e.key.x];
    info.exists = true;
    info.error = e.error;
    for (int q = 0; q < 4; ++q) {
      info.quadrantError[std::size_t(q)] = e.quadrantErrorMetres(q);
    }
    const int vx = g.validX(e.key), vy = g.validY(e.key);
    // Cells, plus a skirt (its outer face) around the tile's four edges.
    info.triangles = 2LL * (vx - 1) * (vy - 1) + 4LL * (vx - 1) + 4LL * (vy - 1);
    // Vertices (cells and the skirt ring) and the samples' texels; indices are shared by every tile of a shape.
    const std::uint64_t samples = std::uint64_t(vx) * vy, ring = 2ull * (vx + vy - 2);
    info.bytes = (samples + ring) * bytesPerVertex + samples * bytesPerSample;
    // Box of a lattice of the tile's data area at its lowest and highest
    // heights, padded for the curvature between lattice points.
    const double step = double(g.step(e.key.level));
    const double x0 = double(g.leafX(e.key)), y0 = double(g.leafY(e.key));
    const double x1 = std::min(x0 + (vx - 1) * step, double(g.width - 1));
    const double y1 = std::min(y0 + (vy - 1) * step, double(g.height - 1));
    constexpr int kLattice = 8;
    Box b{glm::dvec3(1e300), glm::dvec3(-1e300)};
    for (int j = 0; j <= kLattice; ++j) {
      for (int i = 0; i <= kLattice; ++i) {
        for (const float h : {e.minHeight, e.maxHeight}) {
          const auto p = frame.toMetric(x0 + (x1 - x0) * i / kLattice, y0 + (y1 - y0) * j / kLattice, h);
          b.lo = glm::min(b.lo, glm::dvec3(p[0], p[1], p[2]));
          b.hi = glm::max(b.hi, glm::dvec3(p[0], p[1], p[2]));
        }
      }
    }
    if (frame.kind() == FrameKind::Geographic) {
      const double span = std::max(b.hi.x - b.lo.x, b.hi.y - b.lo.y) / kLattice;
      const double pad = span * span / (4 * kEarthRadius) + 1.0;
      b.lo -= glm::dvec3(pad);
      b.hi += glm::dvec3(pad);
      // The local vertical leans away from the frame's z axis by the angle subtended at the
      // Earth's centre: at most the farthest horizontal distance from the frame origin over R.
      const double far = std::hypot(std::max(-b.lo.x, b.hi.x), std::max(-b.lo.y, b.hi.y));
      // (asin over the smallest radius of curvature, the meridian's at the equator: an upper bound.)
      info.verticalTilt = float(std::atan2(far, kMeridianRadiusAtEquator + b.lo.z) * 1.001);
    }
    info.bounds = b;
  }
  return TileTable(g, std::move(levels));
}

LodSelector::LodSelector(TileTable table) : table_(std::move(table)) {}

double verticalErrorFactor(const TileInfo& info, const glm::dvec3& eye) {
  const Box& b = info.bounds;
  const double gap = std::max({0.0, b.lo.z - eye.z, eye.z - b.hi.z});
  if (gap <= 0.0) {
    return 1.0; // the eye is within the tile's height range: a ray can meet the error side on
  }
  const double dx = std::max(std::abs(b.lo.x - eye.x), std::abs(b.hi.x - eye.x));
  const double dy = std::max(std::abs(b.lo.y - eye.y), std::abs(b.hi.y - eye.y));
  const double angle = std::atan2(std::hypot(dx, dy), gap) + double(info.verticalTilt);
  return angle >= 0.5 * M_PI ? 1.0 : std::sin(angle);
}

double LodSelector::screenError(const Camera& camera, const TileKey& k) const {
  return view(camera, Frustum(camera), k).screenError;
}

LodSelector::View LodSelector::view(const Camera& camera, const Frustum& frustum, const TileKey& k) const {
  const TileInfo& info = table_.at(k);
  View v;
  for (int q = 0; q < 4; ++q) {
    // Quadrant q is child q's area: its points lie in the child's box. Where
    // the child is missing (the quadrant holds only the data's edge), the tile's.
    const TileKey child = k.child(q);
    const bool hasChild = table_.contains(child);
    const TileInfo& where = hasChild ? table_.at(child) : info;
    const double error = std::min(double(info.error), info.quadrantError[std::size_t(q)]);
    if ((!hasChild && error <= 0) || !frustum.intersects(where.bounds)) {
      continue;
    }
    v.childrenInView |= hasChild ? 1u << q : 0u;
    if (error > 0) {
      v.screenError = std::max(v.screenError, error * verticalErrorFactor(where, camera.position) *
                                                  camera.pixelsPerMetre(where.bounds.distance(camera.position)));
    }
  }
  return v;
}

double LodSelector::tolerance(const Camera& camera, const Frustum& frustum, const TileKey& k, double threshold) const {
  const TileInfo& info = table_.at(k);
  double slack = 1e300;
  for (int q = 0; q < 4; ++q) {
    // As view(): quadrant q's points lie in child q's box (the tile's where
    // the child is missing), here also where the error is 0, since
    // simplifying adds error there too.
    const TileKey child = k.child(q);
    const TileInfo& where = table_.contains(child) ? table_.at(child) : info;
    if (!frustum.intersects(where.bounds)) {
      continue;
    }
    const double error = std::min(double(info.error), info.quadrantError[std::size_t(q)]);
    const double perMetre =
        verticalErrorFactor(where, camera.position) * camera.pixelsPerMetre(where.bounds.distance(camera.position));
    if (perMetre > 0) {
      slack = std::min(slack, threshold / perMetre - error);
    }
  }
  return slack < 1e300 ? std::max(0.0, slack) : 0.0;
}

RenderingSet LodSelector::select(const Camera& camera, const SelectionOptions& options,
                                 const std::function<bool(const TileKey&)>& resident, const MeshCounts* meshes) const {
  const TileGrid& g = table_.grid();
  const Frustum frustum(camera);
  auto isResident = [&](const TileKey& k) { return !resident || resident(k); };
  RenderingSet set;
  set.tilesPerLevel.assign(g.levels, 0);

  struct Candidate {
    TileKey key;
    double error;
    unsigned childrenInView;
    bool operator<(const Candidate& o) const { return error < o.error; }
  };
  auto candidate = [&](const TileKey& k) {
    const View v = view(camera, frustum, k);
    return Candidate{k, v.screenError, v.childrenInView};
  };
  const TileKey root{0, 0, 0};
  if (!table_.contains(root) || !frustum.intersects(table_.at(root).bounds)) {
    return set;
  }
  if (!isResident(root)) {
    set.fetch.push_back({root, 1e30});
    return set;
  }
  std::priority_queue<Candidate> open;
  open.push(candidate(root));
  std::vector<Candidate> drawn;
  std::int64_t triangles = table_.at(root).triangles;
  std::uint64_t bytes = table_.at(root).bytes;

  std::vector<TileKey> children;
  while (!open.empty()) {
    const Candidate c = open.top();
    open.pop();
    if (c.key.level == g.leafLevel()) {
      drawn.push_back(c);
      continue;
    }
    // Every point of a tile lies in one of its children's boxes.
    if (c.childrenInView == 0) {
      continue; // only the parent's looser box reached into the frustum: nothing of it is in view
    }
    children.clear();
    for (int q = 0; q < 4; ++q) {
      if ((c.childrenInView & (1u << q)) != 0) {
        children.push_back(c.key.child(q));
      }
    }
    if (c.error <= options.pixelThreshold) {
      drawn.push_back(c);
      continue;
    }
    std::int64_t moreTriangles = -table_.at(c.key).triangles;
    std::int64_t moreBytes = -static_cast<std::int64_t>(table_.at(c.key).bytes);
    bool allResident = true;
    for (const TileKey& k : children) {
      moreTriangles += table_.at(k).triangles;
      moreBytes += static_cast<std::int64_t>(table_.at(k).bytes);
      allResident = allResident && isResident(k);
    }
    const bool overTriangles = options.triangleBudget > 0 && triangles + moreTriangles > options.triangleBudget;
    const bool overBytes = options.memoryBudget > 0 && static_cast<std::int64_t>(bytes) + moreBytes >
                                                           static_cast<std::int64_t>(options.memoryBudget);
    if (overTriangles || overBytes) {
      set.budgetLimited = true;
      drawn.push_back(c);
      continue;
    }
    if (!allResident) {
      for (const TileKey& k : children) {
        if (!isResident(k)) {
          set.fetch.push_back({k, c.error});
        }
      }
      drawn.push_back(c); // the best available ancestor stands in meanwhile
      continue;
    }
    triangles += moreTriangles;
    bytes = static_cast<std::uint64_t>(static_cast<std::int64_t>(bytes) + moreBytes);
    for (const TileKey& k : children) {
      open.push(candidate(k));
    }
  }

  std::sort(drawn.begin(), drawn.end(),
            [&](const Candidate& a, const Candidate& b) { return leafMorton(g, a.key) < leafMorton(g, b.key); });
  for (const Candidate& c : drawn) {
    const TileInfo& info = table_.at(c.key);
    RenderTile t;
    t.key = c.key;
    t.triangles = info.triangles;
    const Frustum::Footprint footprint = frustum.footprint(info.bounds);
    t.rect = footprint.rect;
    t.area = footprint.area;
    t.screenError = c.error;
    t.distance = info.bounds.distance(camera.position);
    t.tolerance = c.error <= options.pixelThreshold ? tolerance(camera, frustum, c.key, options.pixelThreshold) : 0.0;
    if (meshes != nullptr) {
      t.triangles = meshes->triangles(c.key, info.triangles, t.tolerance);
    }
    set.triangles += t.triangles;
    set.bytes += info.bytes;
    set.maxScreenError = std::max(set.maxScreenError, c.error);
    set.tilesPerLevel[c.key.level] += 1;
    set.tiles.push_back(t);
  }
  std::stable_sort(set.fetch.begin(), set.fetch.end(),
                   [](const FetchRequest& a, const FetchRequest& b) { return a.priority > b.priority; });
  return set;
}

double footprintWithin(const RenderTile& t, const ScreenRect& window) {
  const long long all = t.rect.area();
  const long long inside = intersect(t.rect, window).area();
  return all > 0 ? std::min(t.area * double(inside) / double(all), double(inside)) : 0.0;
}

} // namespace terrain
