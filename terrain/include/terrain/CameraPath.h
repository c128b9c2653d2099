#pragma once
// Camera paths defined relative to a store's bounds and heights, so that
// each fits any DEM: the thesis's Turn (fly forward and turn in a horizontal
// plane, horizon in view), Zoom (from high above down close to the ground)
// and Fly Over (a larger, faster tour). Keyframes are interpolated with
// centripetal-free uniform Catmull-Rom splines (C1: no jerks between
// keyframes) for both the eye and the point looked at.
//
// Relative keyframe coordinates: u, v in [0, 1] across the store's metric
// bounds (u east, v north); height in metres = minH + h * (maxH - minH) + m.
// A keyframe file may also place a point absolutely: { lon, lat } (a
// geographic store) or { col, row } (leaf samples from the north-west
// corner, any store), with `alt` metres above the datum or `agl` metres
// above the ground (doc/camera-paths.md).

#include <terrain/Camera.h>
#include <terrain/Result.h>
#include <terrain/StoreFormat.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace terrain {

// Far above any real path (200k keyframes take about 25 MB).
inline constexpr std::uint64_t kMaxKeyframeFileBytes = std::uint64_t{256} << 20;

// A point in the relative keyframe coordinates above.
struct RelativePoint {
  double u = 0.5;
  double v = 0.5;
  double h = 0;      // fraction of the height range
  double metres = 0; // added after
};

// One keyframe: the eye and the point looked at.
struct RelativeKeyframe {
  RelativePoint eye;
  RelativePoint target;
};

// The ground's height in metres at leaf sample (col, row), for keyframes
// placed above the ground (TileStore::heightAt).
using GroundHeight = std::function<Result<double>(double col, double row)>;

// A path's keyframes in the metric frame, interpolated by at(). Immutable once made:
// at() may be called from any thread.
class CameraPath {
public:
  // "turn", "zoom" or "flyover".
  static Result<CameraPath> builtin(const std::string& name, const Manifest& store);
  // A built-in path's keyframes, relative to any store.
  static Result<std::vector<RelativeKeyframe>> builtinKeyframes(const std::string& name);
  // Keyframes as a keyframe file that fromFile reads back to the same path.
  static std::string toToml(const std::vector<RelativeKeyframe>& keys, const std::string& name);
  static CameraPath fromKeyframes(const std::vector<RelativeKeyframe>& keys, const Manifest& store);
  // A keyframe file (doc/camera-paths.md): TOML, [[keyframe]] tables with
  // `eye` and `target` = { u, v, h, m }, { lon, lat, alt | agl } or
  // { col, row, alt | agl }. `ground` answers `agl` (none: such a file is
  // refused). Errors name the file, the keyframe and the key.
  // The file must be a regular one of at most kMaxKeyframeFileBytes.
  static Result<CameraPath> fromFile(const std::string& path, const Manifest& store, const GroundHeight& ground = {});
  // The same from the file's text; `path` names it in errors.
  static Result<CameraPath> fromToml(const std::string& text, const std::string& path, const Manifest& store,
                                     const GroundHeight& ground = {});
  // A built-in name, or else a keyframe file.
  static Result<CameraPath> load(const std::string& nameOrFile, const Manifest& store, const GroundHeight& ground = {});
  static std::vector<std::string> builtinNames() { return {"turn", "zoom", "flyover"}; }

  // The camera at t in [0, 1] along the path, for the given viewport. With
  // N keyframes, t = k / (N - 1) is keyframe k's camera exactly (a path of
  // one keyframe per frame replays those cameras).
  Camera at(double t, int width, int height) const;
  const std::vector<glm::dvec3>& eyes() const { return eyes_; }
  // What looks wrong with a keyframe file's cameras, each naming the file and
  // the keyframe: an eye on its target, an eye below the ground (where the
  // reader was given the ground). The path is flown as given.
  const std::vector<std::string>& warnings() const { return warnings_; }

private:
  std::vector<glm::dvec3> eyes_;
  std::vector<glm::dvec3> targets_;
  std::vector<std::string> warnings_;
};

} // namespace terrain
