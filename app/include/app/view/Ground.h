#pragma once
// Ground: what parterra-view knows of the terrain from the store itself,
// beside the frames it draws: the leaf surface's height anywhere (a few
// decoded leaf tiles kept), a metric point's clearance above it, the first
// ground point along a ray (where no depth buffer answers: a parallel frame
// composited without depth), and where a point is in the store's own terms
// (lon/lat, CRS x/y, or samples), for the readouts and for the keyframes
// the K key records. One thread (the viewer's rank 0).

#include <terrain/Camera.h>
#include <terrain/GeoFrame.h>
#include <terrain/TileStore.h>

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace app {

class Ground {
public:
  explicit Ground(const terrain::TileStore& store);

  // Leaf sample (col, row) and the height above the datum of metric point
  // p; none where the inverse does not settle (anywhere near the store, it does).
  std::optional<std::array<double, 3>> sampleOf(const glm::dvec3& p);
  // The leaf surface's height above the datum at sample (col, row); none
  // outside the store or where its tile cannot be read.
  std::optional<double> heightAt(double col, double row);
  // p's height above the leaf surface under it; none outside the store.
  std::optional<double> clearance(const glm::dvec3& p);
  // The first point along the ray from `from` (unit `direction`) where it
  // meets the leaf surface, within `maxDistance`; none if it does not.
  std::optional<glm::dvec3> march(const glm::dvec3& from, const glm::dvec3& direction, double maxDistance);

  // "49.2345 N, 123.4567 W" (geographic), "x 512345.0, y 5234567.0" (the
  // CRS's units), or "col 12.3, row 45.6" (unreferenced).
  std::string where(const glm::dvec3& p);
  // Where p is as a keyframe file writes a point (doc/camera-paths.md):
  // { lon, lat, alt } on a geographic store, { col, row, alt } otherwise;
  // it reads back to p within 1e-6 relative.
  std::string keyframePoint(const glm::dvec3& p);
  // Cameras as a keyframe file, one keyframe each, in the forms above.
  std::string keyframeFile(const std::vector<terrain::Camera>& cameras, const std::string& name);

  const terrain::GeoFrame& frame() const { return frame_; }

private:
  const terrain::TileStore& store_;
  terrain::GeoFrame frame_;
  double lastCol_, lastRow_;   // where the last inverse settled: the next one starts there
  terrain::RecentTiles tiles_; // the leaf tiles read lately
};

// The readouts of the overlay: the camera (where, its altitude above the
// datum and the ground, heading and pitch) and the point under the cursor.
std::string cameraReadout(const terrain::Camera& camera, Ground& ground);
std::string cursorReadout(const std::optional<glm::dvec3>& point, Ground& ground);
// Compass heading (degrees clockwise from north, the frame's +y) and pitch
// (degrees, < 0 looking down) of the camera's view.
double headingDegrees(const terrain::Camera& camera);
double pitchDegrees(const terrain::Camera& camera);

} // namespace app
