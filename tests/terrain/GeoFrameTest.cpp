#include <terrain/GeoFrame.h>

#include <GeographicLib/Geodesic.hpp>
#include <gtest/gtest.h>

#include <cmath>

using namespace terrain;

namespace {

// The N49W124 + N49W123 mosaic's grid.
Manifest n49Mosaic() {
  Manifest m;
  m.frame = FrameKind::Geographic;
  m.width = 2401;
  m.height = 1201;
  m.geoTransform = {-124.0 - 1.0 / 2400, 1.0 / 1200, 0, 50.0 + 1.0 / 2400, 0, -1.0 / 1200};
  m.frameOrigin = GeoFrame::centreOrigin(m.frame, m.geoTransform, m.width, m.height);
  return m;
}

double distance(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

} // namespace

TEST(GeoFrame, SampleCentresSitOnWholeDegrees) {
  const GeoFrame f(n49Mosaic());
  const auto nw = f.sourceXY(0, 0);
  EXPECT_NEAR(nw[0], -124.0, 1e-9);
  EXPECT_NEAR(nw[1], 50.0, 1e-9);
  const auto se = f.sourceXY(2400, 1200);
  EXPECT_NEAR(se[0], -122.0, 1e-9);
  EXPECT_NEAR(se[1], 49.0, 1e-9);
  EXPECT_NEAR(f.sourceXY(1200, 600)[0], -123.0, 1e-9);
}

TEST(GeoFrame, EnuOriginIsTheDatasetCentre) {
  const GeoFrame f(n49Mosaic());
  const auto c = f.toMetric(1200, 600, 0);
  EXPECT_NEAR(c[0], 0, 1e-6);
  EXPECT_NEAR(c[1], 0, 1e-6);
  EXPECT_NEAR(c[2], 0, 1e-6);
  // Height goes straight up at the centre.
  EXPECT_NEAR(f.toMetric(1200, 600, 2000)[2], 2000, 1e-6);
}

TEST(GeoFrame, MetricDistancesMatchGeodesicsAcrossTheMosaic) {
  const GeoFrame f(n49Mosaic());
  const auto& wgs84 = GeographicLib::Geodesic::WGS84();
  // A chord is shorter than the geodesic by about s^3 / (24 R^2): 3.1 m over
  // the 145 km from the west to the east edge along 49.5N.
  auto chord = [](double s) { return s - s * s * s / (24 * 6.38e6 * 6.38e6); };
  const auto a = f.toMetric(0, 600, 0), b = f.toMetric(2400, 600, 0);
  double geodesic = 0;
  wgs84.Inverse(49.5, -124.0, 49.5, -122.0, geodesic);
  EXPECT_GT(geodesic, 144000);
  EXPECT_NEAR(distance(a, b), chord(geodesic), 0.1);
  // Corner to corner, 183 km.
  const auto c = f.toMetric(0, 0, 0), d = f.toMetric(2400, 1200, 0);
  wgs84.Inverse(50.0, -124.0, 49.0, -122.0, geodesic);
  EXPECT_NEAR(distance(c, d), chord(geodesic), 0.1);
  // Neighbouring samples: 60 m apart east-west at 49.5N, 93 m north-south.
  wgs84.Inverse(49.5, -123.0, 49.5, -123.0 + 1.0 / 1200, geodesic);
  EXPECT_NEAR(distance(f.toMetric(1200, 600, 0), f.toMetric(1201, 600, 0)), geodesic, 1e-6);
}

TEST(GeoFrame, EarthCurvatureDropsTheCornersBelowTheOriginPlane) {
  const GeoFrame f(n49Mosaic());
  const auto edge = f.toMetric(0, 600, 0); // ~73 km west
  const double expected = -(edge[0] * edge[0]) / (2 * 6.37e6);
  EXPECT_NEAR(edge[2], expected, 5.0);
  EXPECT_LT(f.toMetric(0, 0, 0)[2], -600.0);
}

TEST(GeoFrame, ProjectedAndUnreferencedFramesArePlanar) {
  Manifest p;
  p.frame = FrameKind::Projected;
  p.width = 101;
  p.height = 51;
  p.geoTransform = {500000, 30, 0, 5300000, 0, -30};
  p.frameOrigin = GeoFrame::centreOrigin(p.frame, p.geoTransform, p.width, p.height);
  const GeoFrame fp(p);
  const auto c = fp.toMetric(50, 25, 7);
  EXPECT_NEAR(c[0], 0, 1e-9);
  EXPECT_NEAR(c[1], 0, 1e-9);
  EXPECT_EQ(c[2], 7);
  EXPECT_NEAR(fp.toMetric(100, 25, 0)[0], 1500, 1e-9);
  EXPECT_NEAR(fp.toMetric(50, 0, 0)[1], 750, 1e-9); // north is +y

  Manifest u;
  u.frame = FrameKind::Unreferenced;
  u.width = 1025;
  u.height = 1025;
  u.spacing = 160;
  const GeoFrame fu(u);
  EXPECT_NEAR(fu.toMetric(0, 0, 0)[0], -512 * 160.0, 1e-9);
  EXPECT_NEAR(fu.toMetric(0, 0, 0)[1], 512 * 160.0, 1e-9);
  EXPECT_NEAR(fu.toMetric(1024, 1024, 0)[0], 512 * 160.0, 1e-9);
}
