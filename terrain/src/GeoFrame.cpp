#include <terrain/GeoFrame.h>

#include <GeographicLib/LocalCartesian.hpp>

#include <cmath>

namespace terrain {

GeoFrame::GeoFrame(const Manifest& m)
    : kind_(m.frame), gt_(m.geoTransform), origin_(m.frameOrigin), spacing_(m.spacing), linearUnit_(m.linearUnit),
      centreCol_(0.5 * (m.width - 1)), centreRow_(0.5 * (m.height - 1)) {
  if (kind_ == FrameKind::Geographic) {
    enu_ = std::make_unique<GeographicLib::LocalCartesian>(origin_[0], origin_[1], origin_[2]);
  }
}

GeoFrame::~GeoFrame() = default;

GeoFrame::GeoFrame(const GeoFrame& o)
    : kind_(o.kind_), gt_(o.gt_), origin_(o.origin_), spacing_(o.spacing_), linearUnit_(o.linearUnit_),
      centreCol_(o.centreCol_), centreRow_(o.centreRow_),
      enu_(o.enu_ ? std::make_unique<GeographicLib::LocalCartesian>(*o.enu_) : nullptr) {}

std::array<double, 2> GeoFrame::sourceXY(double col, double row) const {
  // Samples are pixel centres: +0.5.
  const double px = col + 0.5;
  const double py = row + 0.5;
  return {gt_[0] + px * gt_[1] + py * gt_[2], gt_[3] + px * gt_[4] + py * gt_[5]};
}

std::array<double, 3> GeoFrame::toMetric(double col, double row, double height) const {
  switch (kind_) {
  case FrameKind::Geographic: {
    const auto [lon, lat] = sourceXY(col, row);
    return geographicToMetric(lat, lon, height);
  }
  case FrameKind::Projected: {
    const auto [x, y] = sourceXY(col, row);
    return {(x - origin_[0]) * linearUnit_, (y - origin_[1]) * linearUnit_, height};
  }
  case FrameKind::Unreferenced: return {(col - centreCol_) * spacing_, (centreRow_ - row) * spacing_, height};
  }
  return {};
}

std::array<double, 2> GeoFrame::sampleSpacing(double col, double row) const {
  const auto a = toMetric(col, row, 0), east = toMetric(col + 1, row, 0), south = toMetric(col, row + 1, 0);
  auto dist = [](const std::array<double, 3>& p, const std::array<double, 3>& q) {
    return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) + (p[2] - q[2]) * (p[2] - q[2]));
  };
  return {dist(a, east), dist(a, south)};
}

std::array<double, 3> GeoFrame::geographicToMetric(double lat, double lon, double height) const {
  std::array<double, 3> p{};
  if (enu_) {
    enu_->Forward(lat, lon, height, p[0], p[1], p[2]);
  }
  return p;
}

std::array<double, 3> GeoFrame::metricToGeographic(double x, double y, double z) const {
  std::array<double, 3> g{};
  if (enu_) {
    enu_->Reverse(x, y, z, g[0], g[1], g[2]);
  }
  return g;
}

std::optional<std::array<double, 3>> GeoFrame::toSample(double x, double y, double z, double startCol,
                                                        double startRow) const {
  double col = startCol, row = startRow, h = 0;
  for (int iteration = 0; iteration < 64; ++iteration) {
    const auto q = toMetric(col, row, h), qc = toMetric(col + 1, row, h);
    const auto qr = toMetric(col, row + 1, h), qh = toMetric(col, row, h + 1);
    const double a = qc[0] - q[0], b = qr[0] - q[0], c = qc[1] - q[1], d = qr[1] - q[1], dz = qh[2] - q[2];
    const double det = a * d - b * c;
    if (!std::isfinite(det) || det == 0 || !(dz > 0)) {
      return std::nullopt;
    }
    const double dx = x - q[0], dy = y - q[1];
    const double dc = (d * dx - b * dy) / det, dr = (a * dy - c * dx) / det, dh = (z - q[2]) / dz;
    col += dc;
    row += dr;
    h += dh;
    if (std::abs(dc) < 1e-7 && std::abs(dr) < 1e-7 && std::abs(dh) < 1e-6) {
      return std::array<double, 3>{col, row, h};
    }
  }
  return std::nullopt;
}

std::array<double, 3> GeoFrame::centreOrigin(FrameKind kind, const std::array<double, 6>& gt, int width, int height) {
  const double px = 0.5 * (width - 1) + 0.5;
  const double py = 0.5 * (height - 1) + 0.5;
  const double x = gt[0] + px * gt[1] + py * gt[2];
  const double y = gt[3] + px * gt[4] + py * gt[5];
  if (kind == FrameKind::Geographic) {
    return {y, x, 0.0}; // lat, lon, h
  }
  return {x, y, 0.0};
}

} // namespace terrain
