#include <terrain/CameraPath.h>

#include <terrain/GeoFrame.h>
#include <terrain/StoreValidator.h>
#include <terrain/TomlText.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>

namespace terrain {

namespace {

glm::dvec3 toMetric(const RelativePoint& p, const Manifest& m) {
  const auto& b = m.metricBounds;
  const double lo = m.levelStats.empty() ? 0.0 : m.levelStats.back().minHeight;
  const double hi = m.levelStats.empty() ? 0.0 : m.levelStats.back().maxHeight;
  return {b[0] + p.u * (b[3] - b[0]), b[1] + p.v * (b[4] - b[1]), lo + p.h * (hi - lo) + p.metres};
}

glm::dvec3 catmullRom(const std::vector<glm::dvec3>& p, double t) {
  const int n = static_cast<int>(p.size());
  if (n == 0) {
    return glm::dvec3(0.0); // an empty path: the frame origin
  }
  if (n == 1) {
    return p[0];
  }
  double x = std::clamp(t, 0.0, 1.0) * (n - 1);
  if (std::abs(x - std::round(x)) < 1e-9) { // a keyframe's own t: its point, not the spline's rounding near it
    return p[static_cast<std::size_t>(std::lround(x))];
  }
  const int i = std::min(static_cast<int>(x), n - 2);
  const double s = x - i;
  const glm::dvec3& p0 = p[std::max(i - 1, 0)];
  const glm::dvec3& p1 = p[i];
  const glm::dvec3& p2 = p[i + 1];
  const glm::dvec3& p3 = p[std::min(i + 2, n - 1)];
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s * s +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * s * s * s);
}

// One keyframe point of a file, in the store's metric frame: relative
// { u, v, h, m }, geographic { lon, lat } or sample { col, row } with `alt`
// (above the datum) or `agl` (above the ground). `where` names it.
Result<glm::dvec3> keyPoint(const toml::table& p, const std::string& where, const Manifest& store,
                            const GeoFrame& frame, const GroundHeight& ground) {
  std::map<std::string, double> given;
  for (const auto& [field, value] : p) {
    const std::string f(field.str());
    static const std::set<std::string> known = {"u", "v", "h", "m", "lon", "lat", "col", "row", "alt", "agl"};
    if (known.count(f) == 0) {
      return fail(where + "." + f + " is not one of u, v, h, m (relative), lon, lat, col, row, alt, agl");
    }
    const auto number = value.value<double>();
    if (!number || !std::isfinite(*number) || std::abs(*number) > 1e9) {
      return fail(where + "." + f + " is not a finite number of at most 1e9");
    }
    given[f] = *number;
  }
  auto has = [&](const char* f) { return given.count(f) != 0; };
  const bool relative = has("u") || has("v") || has("h") || has("m");
  const bool geographic = has("lon") || has("lat");
  const bool sample = has("col") || has("row");
  if (int(relative) + int(geographic) + int(sample) > 1) {
    return fail(where + " mixes relative (u, v, h, m), geographic (lon, lat) and sample (col, row) coordinates");
  }
  if (relative || (!geographic && !sample)) {
    if (has("alt") || has("agl")) {
      return fail(where + ": alt and agl go with lon, lat or col, row (relative points take h and m)");
    }
    auto value = [&](const char* f, double fallback) { return has(f) ? given[f] : fallback; };
    return toMetric(RelativePoint{value("u", 0.5), value("v", 0.5), value("h", 0.0), value("m", 0.0)}, store);
  }
  const char* x = geographic ? "lon" : "col";
  const char* y = geographic ? "lat" : "row";
  if (!has(x) || !has(y)) {
    return fail(where + " needs both " + x + " and " + y);
  }
  if (has("alt") == has("agl")) {
    return fail(where + " needs one of alt (metres above the datum) or agl (metres above the ground)");
  }
  if (geographic && store.frame != FrameKind::Geographic) {
    return fail(where + ": lon, lat need a geographic store (this one is not: place the point by col, row)");
  }
  if (geographic && (std::abs(given["lat"]) > 90 || std::abs(given["lon"]) > 540)) {
    return fail(where + ": lat " + std::to_string(given["lat"]) + ", lon " + std::to_string(given["lon"]) +
                " is not a place on the globe (expected lat in [-90, 90], lon in [-540, 540])");
  }
  // Leaf sample coordinates of the point (the source's axes are linear in them).
  double col = given[x], row = given[y];
  if (geographic) {
    const auto o = frame.sourceXY(0, 0), e = frame.sourceXY(1, 0), s = frame.sourceXY(0, 1);
    // Longitudes name the same place modulo 360: the one nearest the store's
    // centre (a store across the antimeridian spans 179.5 .. 180.5, where
    // lon -179.7 is 180.3).
    const double centre = o[0] + (e[0] - o[0]) * 0.5 * double(store.width - 1);
    given[x] -= 360.0 * std::round((given[x] - centre) / 360.0);
    col = (given[x] - o[0]) / (e[0] - o[0]);
    row = (given[y] - o[1]) / (s[1] - o[1]);
  }
  double height = has("alt") ? given["alt"] : 0.0;
  if (has("agl")) {
    if (!ground) {
      return fail(where + ".agl needs the store's heights, which this reader was not given");
    }
    auto below = ground(col, row);
    if (!below) {
      return fail(where + ".agl: " + below.error());
    }
    height = *below + given["agl"];
  }
  const auto m = geographic ? frame.geographicToMetric(given[y], given[x], height) : frame.toMetric(col, row, height);
  if (!std::isfinite(m[0]) || !std::isfinite(m[1]) || !std::isfinite(m[2])) {
    return fail(where + " lands at a non-finite point of the store's frame (coordinates too far from the store)");
  }
  return glm::dvec3(m[0], m[1], m[2]);
}

// The leaf sample (col, row) and the height above the datum of metric point
// `p` (GeoFrame::toSample); none outside the store or where it does not settle.
std::optional<std::array<double, 3>> sampleAt(const GeoFrame& frame, const Manifest& store, const glm::dvec3& p) {
  const auto s = frame.toSample(p.x, p.y, p.z, 0.5 * (store.width - 1), 0.5 * (store.height - 1));
  if (!s) {
    return std::nullopt;
  }
  const auto [col, row, h] = *s;
  const bool inside = col >= 0 && row >= 0 && col <= store.width - 1 && row <= store.height - 1;
  return inside ? s : std::nullopt;
}

// What looks wrong with keyframe `where`'s camera, "" when nothing: an eye
// on its target (no direction to look), or an eye below the ground (the
// ground where the eye is, from `ground`; unknown outside the store).
std::string keyframeProblem(const glm::dvec3& eye, const glm::dvec3& target, const std::string& where,
                            const Manifest& store, const GeoFrame& frame, const GroundHeight& ground) {
  char text[256];
  if (glm::length(target - eye) <= 1e-9 * std::max(1.0, glm::length(eye))) {
    std::snprintf(text, sizeof text,
                  ": eye and target are the same point (%.2f, %.2f, %.2f m): the camera has no "
                  "direction to look",
                  eye.x, eye.y, eye.z);
    return where + text;
  }
  if (!ground) {
    return "";
  }
  const auto sample = sampleAt(frame, store, eye);
  if (!sample) {
    return "";
  }
  const auto height = ground((*sample)[0], (*sample)[1]);
  if (!height) {
    return "";
  }
  const double below = *height - (*sample)[2];
  if (below > 1e-3) {
    std::snprintf(text, sizeof text,
                  ": eye is %.1f m below the ground (%.1f m at col %.1f, row %.1f): the camera "
                  "looks from inside the terrain",
                  below, *height, (*sample)[0], (*sample)[1]);
    return where + text;
  }
  return "";
}

} // namespace

CameraPath CameraPath::fromKeyframes(const std::vector<RelativeKeyframe>& keys, const Manifest& store) {
  CameraPath path;
  for (const auto& k : keys) {
    path.eyes_.push_back(toMetric(k.eye, store));
    path.targets_.push_back(toMetric(k.target, store));
  }
  return path;
}

Result<CameraPath> CameraPath::builtin(const std::string& name, const Manifest& store) {
  auto keys = builtinKeyframes(name);
  if (!keys) {
    return fail(keys.error());
  }
  return fromKeyframes(*keys, store);
}

Result<std::vector<RelativeKeyframe>> CameraPath::builtinKeyframes(const std::string& name) {
  std::vector<RelativeKeyframe> k;
  if (name == "turn") {
    // Low over the southern part, flying north, then turning east: the
    // horizon stays in view, as in the thesis's Figure 4.10 (top row).
    for (int i = 0; i <= 8; ++i) {
      const double a = i / 8.0;       // 0..1
      const double heading = a * 1.4; // radians turned, north to about east-north-east
      const double u = 0.35 + 0.25 * std::sin(heading) * a;
      const double v = 0.15 + 0.35 * a;
      k.push_back({{u, v, 0.9, 300.0}, {u + 0.3 * std::sin(heading), v + 0.3 * std::cos(heading), 0.3, 0.0}});
    }
  } else if (name == "zoom") {
    // From high above the centre down to close over the ground (Figure 4.10,
    // bottom row), looking down and slightly ahead.
    const double heights[] = {6.0, 3.5, 2.0, 1.2, 0.8, 0.55};
    for (int i = 0; i < 6; ++i) {
      const double a = i / 5.0;
      k.push_back({{0.5, 0.42 + 0.05 * a, heights[i], 150.0}, {0.5, 0.5 + 0.05 * a, 0.3, 0.0}});
    }
  } else if (name == "flyover") {
    // A larger, faster loop around the whole terrain.
    for (int i = 0; i <= 12; ++i) {
      const double a = 2.0 * 3.14159265358979 * i / 12.0;
      const double u = 0.5 + 0.35 * std::sin(a), v = 0.5 - 0.35 * std::cos(a);
      k.push_back({{u, v, 1.2, 500.0}, {0.5 + 0.1 * std::sin(a + 0.8), 0.5 - 0.1 * std::cos(a + 0.8), 0.2, 0.0}});
    }
  } else {
    return fail("unknown camera path '" + name + "' (expected turn, zoom or flyover)");
  }
  return k;
}

std::string CameraPath::toToml(const std::vector<RelativeKeyframe>& keys, const std::string& name) {
  std::ostringstream out;
  out << "# Camera path keyframes (doc/camera-paths.md): u, v across the store's metric bounds,\n"
         "# height = lowest + h * (highest - lowest) + m metres.\n"
      << "name = " << toml::value<std::string>(name) << "\n";
  // Shortest text that reads back to the same double: the file flies the same frames.
  auto number = [](double x) {
    std::array<char, 32> text{};
    const auto end = std::to_chars(text.data(), text.data() + text.size(), x).ptr;
    return std::string(text.data(), end);
  };
  auto point = [&](const RelativePoint& p) {
    return "{ u = " + number(p.u) + ", v = " + number(p.v) + ", h = " + number(p.h) + ", m = " + number(p.metres) +
           " }";
  };
  for (const RelativeKeyframe& k : keys) {
    out << "\n[[keyframe]]\neye = " << point(k.eye) << "\ntarget = " << point(k.target) << "\n";
  }
  return out.str();
}

Result<CameraPath> CameraPath::fromFile(const std::string& path, const Manifest& store, const GroundHeight& ground) {
  auto bytes = readStoreFile(path, kMaxKeyframeFileBytes);
  if (!bytes) {
    return fail(bytes.error());
  }
  return fromToml(std::string(bytes->begin(), bytes->end()), path, store, ground);
}

Result<CameraPath> CameraPath::fromToml(const std::string& text, const std::string& path, const Manifest& store,
                                        const GroundHeight& ground) {
  if (auto ascii = checkTomlText(text, path); !ascii) {
    return fail(ascii.error());
  }
  toml::table doc;
  try {
    doc = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::string where = path;
    if (e.source().begin) {
      where += ":" + std::to_string(e.source().begin.line) + ":" + std::to_string(e.source().begin.column);
    }
    return fail(where + ": " + std::string(e.description()));
  }
  for (const auto& [key, value] : doc) {
    if (key.str() != "keyframe" && key.str() != "name" && key.str() != "description") {
      return fail(path + ": unknown key '" + std::string(key.str()) + "' (expected name, description, keyframe)");
    }
  }
  const toml::array* frames = doc["keyframe"].as_array();
  if (frames == nullptr || frames->empty()) {
    return fail(path + ": no [[keyframe]] tables (expected at least one)");
  }
  const GeoFrame frame(store);
  CameraPath out;
  for (std::size_t i = 0; i < frames->size(); ++i) {
    const toml::table* k = frames->get(i)->as_table();
    const std::string where = path + ": keyframe " + std::to_string(i + 1);
    if (k == nullptr) {
      return fail(where + ": not a table");
    }
    for (const auto& [key, value] : *k) {
      if (key.str() != "eye" && key.str() != "target") {
        return fail(where + ": unknown key '" + std::string(key.str()) + "' (expected eye, target)");
      }
    }
    for (const char* name : {"eye", "target"}) {
      const toml::table* p = (*k)[name].as_table();
      if (p == nullptr) {
        return fail(where + ": '" + name +
                    "' missing (expected { u, v, h, m }, { lon, lat, alt } or { col, row, alt })");
      }
      auto point = keyPoint(*p, where + ": " + name, store, frame, ground);
      if (!point) {
        return fail(point.error());
      }
      (std::string(name) == "eye" ? out.eyes_ : out.targets_).push_back(*point);
    }
    if (std::string problem = keyframeProblem(out.eyes_.back(), out.targets_.back(), where, store, frame, ground);
        !problem.empty()) {
      out.warnings_.push_back(std::move(problem));
    }
  }
  return out;
}

Result<CameraPath> CameraPath::load(const std::string& nameOrFile, const Manifest& store, const GroundHeight& ground) {
  const auto names = builtinNames();
  if (std::find(names.begin(), names.end(), nameOrFile) != names.end()) {
    return builtin(nameOrFile, store);
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(nameOrFile, ec)) {
    return fail("camera path '" + nameOrFile + "' is neither turn, zoom, flyover nor a keyframe file");
  }
  return fromFile(nameOrFile, store, ground);
}

Camera CameraPath::at(double t, int width, int height) const {
  Camera c;
  c.width = width;
  c.height = height;
  c.position = catmullRom(eyes_, t);
  c.target = catmullRom(targets_, t);
  if (glm::length(c.target - c.position) < 1e-6) {
    c.target = c.position + glm::dvec3(0, 1, 0);
  }
  // Reversed-Z float depth keeps far terrain ordered even with a near plane
  // this close, so a camera just above the ground does not clip it.
  c.nearPlane = 0.5;
  return c;
}

} // namespace terrain
