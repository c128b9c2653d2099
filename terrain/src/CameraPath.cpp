#include <terrain/CameraPath.h>

#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <filesystem>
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
  const double x = std::clamp(t, 0.0, 1.0) * (n - 1);
  const int i = std::min(static_cast<int>(x), n - 2);
  const double s = x - i;
  const glm::dvec3& p0 = p[std::max(i - 1, 0)];
  const glm::dvec3& p1 = p[i];
  const glm::dvec3& p2 = p[i + 1];
  const glm::dvec3& p3 = p[std::min(i + 2, n - 1)];
  return 0.5 * ((2.0 * p1) + (-p0 + p2) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s * s +
                (-p0 + 3.0 * p1 - 3.0 * p2 + p3) * s * s * s);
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

Result<CameraPath> CameraPath::fromFile(const std::string& path, const Manifest& store) {
  toml::table doc;
  try {
    doc = toml::parse_file(path);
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
  std::vector<RelativeKeyframe> keys;
  for (std::size_t i = 0; i < frames->size(); ++i) {
    const toml::table* k = frames->get(i)->as_table();
    const std::string where = path + ": keyframe " + std::to_string(i + 1);
    if (k == nullptr) {
      return fail(where + ": not a table");
    }
    RelativeKeyframe frame;
    for (const auto& entry : {std::pair{"eye", &frame.eye}, std::pair{"target", &frame.target}}) {
      const char* name = entry.first; // a plain variable: lambdas below capture it
      RelativePoint* point = entry.second;
      const toml::table* p = (*k)[name].as_table();
      if (p == nullptr) {
        return fail(where + ": '" + name + "' missing (expected { u = .., v = .., h = .., m = .. })");
      }
      for (const auto& [field, _] : *p) {
        const auto f = field.str();
        if (f != "u" && f != "v" && f != "h" && f != "m") {
          return fail(where + ": " + name + "." + std::string(f) + " is not one of u, v, h, m");
        }
      }
      auto number = [&](const char* field, double fallback) -> Result<double> {
        const toml::node* n = p->get(field);
        if (n == nullptr) {
          return fallback;
        }
        if (auto v = n->value<double>()) {
          return *v;
        }
        return fail(where + ": " + name + "." + field + " is not a number");
      };
      auto u = number("u", 0.5), v = number("v", 0.5), h = number("h", 0.0), m = number("m", 0.0);
      for (const auto* r : {&u, &v, &h, &m}) {
        if (!*r) {
          return fail(r->error());
        }
      }
      *point = RelativePoint{*u, *v, *h, *m};
    }
    keys.push_back(frame);
  }
  return fromKeyframes(keys, store);
}

Result<CameraPath> CameraPath::load(const std::string& nameOrFile, const Manifest& store) {
  const auto names = builtinNames();
  if (std::find(names.begin(), names.end(), nameOrFile) != names.end()) {
    return builtin(nameOrFile, store);
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(nameOrFile, ec)) {
    return fail("camera path '" + nameOrFile + "' is neither turn, zoom, flyover nor a keyframe file");
  }
  return fromFile(nameOrFile, store);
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
