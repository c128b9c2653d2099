#include <app/view/Ground.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace app {

Ground::Ground(const terrain::TileStore& store)
    : store_(store), frame_(store.manifest()), lastCol_(0.5 * (store.grid().width - 1)),
      lastRow_(0.5 * (store.grid().height - 1)), tiles_(store, 16) {}

std::optional<std::array<double, 3>> Ground::sampleOf(const glm::dvec3& p) {
  auto s = frame_.toSample(p.x, p.y, p.z, lastCol_, lastRow_);
  if (!s) { // far from where the last one settled: from the centre
    s = frame_.toSample(p.x, p.y, p.z, 0.5 * (store_.grid().width - 1), 0.5 * (store_.grid().height - 1));
  }
  if (s) {
    lastCol_ = (*s)[0];
    lastRow_ = (*s)[1];
  }
  return s;
}

std::optional<double> Ground::heightAt(double col, double row) {
  const terrain::TileGrid& g = store_.grid();
  if (!(col >= 0 && row >= 0 && col <= g.width - 1 && row <= g.height - 1)) {
    return std::nullopt;
  }
  const int level = g.leafLevel();
  const terrain::TileKey key{level, std::min(int(col) / g.tileSize, g.tilesX(level) - 1),
                             std::min(int(row) / g.tileSize, g.tilesY(level) - 1)};
  const auto tile = tiles_.get(key);
  if (!tile) {
    return std::nullopt; // the frames say which tiles could not be read
  }
  const terrain::Tile& t = **tile;
  return store_.toMetres(float(t.rawSurfaceAt(col - double(key.x) * g.tileSize, row - double(key.y) * g.tileSize)));
}

std::optional<double> Ground::clearance(const glm::dvec3& p) {
  const auto s = sampleOf(p);
  if (!s) {
    return std::nullopt;
  }
  const auto height = heightAt((*s)[0], (*s)[1]);
  return height ? std::optional<double>((*s)[2] - *height) : std::nullopt;
}

std::optional<glm::dvec3> Ground::march(const glm::dvec3& from, const glm::dvec3& direction, double maxDistance) {
  const auto spacing = frame_.sampleSpacing(0.5 * (store_.grid().width - 1), 0.5 * (store_.grid().height - 1));
  const double fine = 0.5 * std::min(spacing[0], spacing[1]);
  // Only where the ray crosses the store's box (its metric bounds, a sample
  // wider): outside it there is no ground to meet.
  const auto& b = store_.manifest().metricBounds;
  double enter = 0, leave = maxDistance;
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = b[std::size_t(axis)] - 2 * fine, hi = b[std::size_t(axis) + 3] + 2 * fine;
    const double o = from[axis], d = direction[axis];
    if (std::abs(d) < 1e-12) {
      if (o < lo || o > hi) {
        return std::nullopt;
      }
      continue;
    }
    const double t0 = (lo - o) / d, t1 = (hi - o) / d;
    enter = std::max(enter, std::min(t0, t1));
    leave = std::min(leave, std::max(t0, t1));
  }
  if (!(enter <= leave)) {
    return std::nullopt;
  }
  double t = enter, previous = enter;
  std::optional<double> above = clearance(from + direction * t);
  if (above && *above <= 0) {
    return from + direction * t;
  }
  while (t < leave) {
    // Steps of a third of the height above the ground (slopes to 70
    // degrees are not stepped over), never under half a sample; where the
    // inverse finds no sample (a corner of the box outside the data), of 16.
    previous = t;
    t += above ? std::max(fine, *above / 3) : 32 * fine;
    above = clearance(from + direction * t);
    if (above && *above <= 0) {
      double lo = previous, hi = t; // bisect the crossing to a centimetre
      for (int i = 0; i < 60 && hi - lo > 0.01; ++i) {
        const double mid = 0.5 * (lo + hi);
        const auto a = clearance(from + direction * mid);
        (a && *a <= 0 ? hi : lo) = mid;
      }
      return from + direction * hi;
    }
  }
  return std::nullopt;
}

std::string Ground::where(const glm::dvec3& p) {
  char text[96];
  switch (frame_.kind()) {
  case terrain::FrameKind::Geographic: {
    const auto [lat, lon, h] = frame_.metricToGeographic(p.x, p.y, p.z);
    std::snprintf(text, sizeof text, "%.5f %c, %.5f %c", std::abs(lat), lat >= 0 ? 'N' : 'S', std::abs(lon),
                  lon >= 0 ? 'E' : 'W');
    return text;
  }
  case terrain::FrameKind::Projected: {
    const auto s = sampleOf(p);
    if (!s) {
      return "outside the frame";
    }
    const auto [x, y] = frame_.sourceXY((*s)[0], (*s)[1]);
    std::snprintf(text, sizeof text, "x %.1f, y %.1f", x, y);
    return text;
  }
  case terrain::FrameKind::Unreferenced: break;
  }
  const auto s = sampleOf(p);
  if (!s) {
    return "outside the frame";
  }
  std::snprintf(text, sizeof text, "col %.1f, row %.1f", (*s)[0], (*s)[1]);
  return text;
}

std::string Ground::keyframePoint(const glm::dvec3& p) {
  char text[160];
  if (frame_.kind() == terrain::FrameKind::Geographic) {
    const auto [lat, lon, h] = frame_.metricToGeographic(p.x, p.y, p.z);
    std::snprintf(text, sizeof text, "{ lon = %.12f, lat = %.12f, alt = %.6f }", lon, lat, h);
    return text;
  }
  const auto s = sampleOf(p);
  if (!s) { // cannot happen for the linear frames; said rather than guessed
    return "";
  }
  std::snprintf(text, sizeof text, "{ col = %.9f, row = %.9f, alt = %.6f }", (*s)[0], (*s)[1], (*s)[2]);
  return text;
}

std::string Ground::keyframeFile(const std::vector<terrain::Camera>& cameras, const std::string& name) {
  std::string out = "# Recorded by parterra-view (K): one keyframe per press. Fly it with\n"
                    "# parterra-render STORE --path FILE --frames N (doc/camera-paths.md).\n";
  out += "name = \"" + name + "\"\n";
  for (const terrain::Camera& c : cameras) {
    out += "\n[[keyframe]]\neye = " + keyframePoint(c.position) + "\ntarget = " + keyframePoint(c.target) + "\n";
  }
  return out;
}

double headingDegrees(const terrain::Camera& camera) {
  const glm::dvec3 f = camera.forward();
  if (std::hypot(f.x, f.y) < 1e-9) { // straight down or up: the screen's up is north
    return 0;
  }
  const double degrees = std::atan2(f.x, f.y) * 180.0 / 3.14159265358979;
  return degrees < 0 ? degrees + 360 : degrees;
}

double pitchDegrees(const terrain::Camera& camera) {
  return std::asin(std::clamp(camera.forward().z, -1.0, 1.0)) * 180.0 / 3.14159265358979;
}

std::string cameraReadout(const terrain::Camera& camera, Ground& ground) {
  char text[200];
  const auto s = ground.sampleOf(camera.position);
  const auto floor = s ? ground.heightAt((*s)[0], (*s)[1]) : std::nullopt;
  const double datum =
      ground.frame().kind() == terrain::FrameKind::Geographic
          ? ground.frame().metricToGeographic(camera.position.x, camera.position.y, camera.position.z)[2]
          : (s ? (*s)[2] : camera.position.z);
  std::string above = "no ground under it";
  if (floor) {
    char a[64];
    std::snprintf(a, sizeof a, "%.0f m above the ground", datum - *floor);
    above = a;
  }
  std::snprintf(text, sizeof text, "camera %s, %.0f m above the datum, %s; heading %.0f, pitch %.0f",
                ground.where(camera.position).c_str(), datum, above.c_str(), headingDegrees(camera),
                pitchDegrees(camera));
  return text;
}

std::string cursorReadout(const std::optional<glm::dvec3>& point, Ground& ground) {
  if (!point) {
    return "cursor: sky";
  }
  const auto s = ground.sampleOf(*point);
  char text[160];
  std::snprintf(text, sizeof text, "cursor %s, ground %.1f m", ground.where(*point).c_str(), s ? (*s)[2] : point->z);
  return text;
}

} // namespace app
