#include <loadbalance/FillFit.h>

#include <algorithm>
#include <cmath>

namespace loadbalance {

FillFit::FillFit(double fallback, double forgetting)
    : fallback_(std::isfinite(fallback) ? std::clamp(fallback, 0.0, kMaxWeight) : 0.0),
      forgetting_(std::isfinite(forgetting) ? std::clamp(forgetting, 1e-3, 1.0) : 1.0), weight_(fallback_) {}

void FillFit::add(const std::vector<RankReport>& reports) {
  for (const RankReport& r : reports) {
    const bool valid = std::isfinite(r.drawMs) && std::isfinite(r.triangles) && std::isfinite(r.pixels) &&
                       r.drawMs >= 0 && r.triangles > 0 && r.pixels >= 0;
    if (!valid) {
      continue;
    }
    const std::array<double, 3> x{r.triangles, r.pixels, 1.0};
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j) {
        xx_[i][j] = forgetting_ * xx_[i][j] + x[i] * x[j];
      }
      xy_[i] = forgetting_ * xy_[i] + x[i] * r.drawMs;
    }
    yy_ = forgetting_ * yy_ + r.drawMs * r.drawMs;
    samples_ = forgetting_ * samples_ + 1;
    ++seen_;
  }
  refit();
}

void FillFit::refit() {
  fitted_ = false;
  weight_ = fallback_;
  if (seen_ < kMinSamples) {
    return;
  }
  // Centred and scaled: the spread of triangles and of pixels, and their
  // covariance, from the sums (the constant absorbs the means).
  const double n = xx_[2][2];
  const double mt = xx_[0][2] / n, mp = xx_[1][2] / n, my = xy_[2] / n;
  const double tt = xx_[0][0] / n - mt * mt, pp = xx_[1][1] / n - mp * mp, tp = xx_[0][1] / n - mt * mp;
  const double ty = xy_[0] / n - mt * my, py = xy_[1] / n - mp * my;
  if (!(tt > 0) || !(pp > 0)) {
    return; // one of them never varied: nothing to tell them apart
  }
  // The samples must spread in both: the correlation of triangles and
  // pixels well away from +-1, or the split between a and b is noise.
  const double corr = tp / std::sqrt(tt * pp);
  if (!(std::abs(corr) < 0.95)) {
    return;
  }
  const double det = tt * pp - tp * tp;
  const double a = (ty * pp - py * tp) / det;
  const double b = (py * tt - ty * tp) / det;
  if (!(a > 0) || !std::isfinite(b)) {
    return;
  }
  // b's standard error from the residuals (3 parameters fitted): a pixel
  // term the noise could have made is no measurement (sort-first's equal
  // strips hold nearly equal pixels, so there it often is not).
  const double residual = std::max(0.0, xx_[2][2] * (yy_ / n - my * my - a * ty - b * py));
  const double dof = samples_ - 3;
  if (!(dof > 0)) {
    return;
  }
  const double seB = std::sqrt(residual / dof * tt / (det * n));
  if (!(std::abs(b) >= 2 * seB)) {
    return;
  }
  weight_ = std::clamp(b / a, 0.0, kMaxWeight);
  fitted_ = true;
}

} // namespace loadbalance
