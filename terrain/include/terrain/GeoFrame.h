#pragma once
// GeoFrame: where a leaf sample is, in the store's metric frame (metres).
//
//  - Geographic stores (SRTM: lon/lat on WGS84) map through a local
//    east-north-up frame whose origin is the dataset centre at height 0,
//    computed with GeographicLib, so distances and the Earth's curvature are
//    right over large mosaics (z falls off away from the centre).
//  - Projected stores map planar: x/y relative to the dataset centre, CRS
//    units times the linear unit, z = height.
//  - Unreferenced stores use the user's spacing, x east, y north, the origin
//    at the dataset centre.
// Immutable after construction; safe to share between threads.

#include <terrain/StoreFormat.h>

#include <array>
#include <memory>
#include <optional>

namespace GeographicLib {
class LocalCartesian;
}

namespace terrain {

class GeoFrame {
public:
  explicit GeoFrame(const Manifest& manifest);
  ~GeoFrame();
  GeoFrame(const GeoFrame&);
  GeoFrame& operator=(const GeoFrame&) = delete;

  FrameKind kind() const { return kind_; }
  // Source coordinates (lon/lat in degrees, or CRS x/y) of leaf sample (col,row).
  std::array<double, 2> sourceXY(double col, double row) const;
  // Metric position of leaf sample (col,row) at `height` metres.
  std::array<double, 3> toMetric(double col, double row, double height) const;
  // Metres between leaf sample (col,row) and its east and its south neighbour.
  std::array<double, 2> sampleSpacing(double col, double row) const;
  // Metric position of a geographic point (Geographic frames only).
  std::array<double, 3> geographicToMetric(double lat, double lon, double height) const;
  // Its inverse: latitude, longitude (degrees) and height above the datum of
  // metric point (x, y, z) (Geographic frames only; exact, anywhere).
  std::array<double, 3> metricToGeographic(double x, double y, double z) const;
  // toMetric's inverse: the leaf sample (col, row) and the height above the
  // datum of metric point (x, y, z), by Newton's method (linear for
  // projected and unreferenced frames, nearly so for a geographic one), from
  // sample (startCol, startRow). None where it does not settle (the point
  // lies outside the store need not stop it: col and row may lie outside).
  std::optional<std::array<double, 3>> toSample(double x, double y, double z, double startCol, double startRow) const;

  // The origin to use for a frame of this source: the centre sample's
  // lat/lon (Geographic) or source x/y (others).
  static std::array<double, 3> centreOrigin(FrameKind kind, const std::array<double, 6>& geoTransform, int width,
                                            int height);

private:
  FrameKind kind_;
  std::array<double, 6> gt_;
  std::array<double, 3> origin_;
  double spacing_;
  double linearUnit_;
  double centreCol_;
  double centreRow_;
  std::unique_ptr<GeographicLib::LocalCartesian> enu_;
};

} // namespace terrain
