#include <loadbalance/FillFit.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace loadbalance {

FillFit::FillFit(double fallback, double forgetting)
    : fallback_(std::isfinite(fallback) ? std::clamp(fallback, 0.0, kMaxWeight) : 0.0),
      forgetting_(std::isfinite(forgetting) ? std::clamp(forgetting, 1e-3, 1.0) : 1.0), weight_(fallback_) {}

void FillFit::add(const std::vector<RankReport>& reports) {
  std::vector<const RankReport*> valid;
  double mt = 0, mp = 0, my = 0;
  for (const RankReport& r : reports) {
    if (std::isfinite(r.drawMs) && std::isfinite(r.triangles) && std::isfinite(r.pixels) && r.drawMs >= 0 &&
        r.triangles > 0 && r.pixels >= 0) {
      valid.push_back(&r);
      mt += r.triangles;
      mp += r.pixels;
      my += r.drawMs;
    }
  }
  if (valid.size() < 2) {
    return; // one rank's figures say nothing of how ranks differ
  }
  const double m = double(valid.size());
  mt /= m;
  mp /= m;
  my /= m;
  // This frame's sums, added only when finite: figures that are finite
  // but absurd (a rank's report) must not overflow the run's fit for good.
  double tt = 0, pp = 0, tp = 0, ty = 0, py = 0, yy = 0;
  for (const RankReport* r : valid) {
    const double t = r->triangles - mt, p = r->pixels - mp, y = r->drawMs - my;
    tt += t * t;
    pp += p * p;
    tp += t * p;
    ty += t * y;
    py += p * y;
    yy += y * y;
  }
  for (const double v : {tt, pp, tp, ty, py, yy}) {
    if (!std::isfinite(v)) {
      return;
    }
  }
  const double keep = std::pow(forgetting_, m);
  tt_ = keep * tt_ + tt;
  pp_ = keep * pp_ + pp;
  tp_ = keep * tp_ + tp;
  ty_ = keep * ty_ + ty;
  py_ = keep * py_ + py;
  yy_ = keep * yy_ + yy;
  samples_ = keep * samples_ + m;
  frames_ = keep * frames_ + 1;
  seen_ += int(valid.size());
  refit();
}

void FillFit::refit() {
  fitted_ = false;
  weight_ = fallback_;
  if (seen_ < kMinSamples || !(tt_ > 0) || !(pp_ > 0)) {
    return; // too few, or one of them never varied within a frame: nothing to tell them apart
  }
  // The samples must spread in both: the correlation of triangles and
  // pixels away from +-1, or the split between a and b is noise. (A good
  // split makes them anti-correlated within a frame: the ranks that fill
  // more draw fewer triangles. The standard error below is the real test.)
  const double corr = tp_ / std::sqrt(tt_ * pp_);
  if (!(std::abs(corr) < 0.995)) {
    return;
  }
  const double det = tt_ * pp_ - tp_ * tp_;
  const double a = (ty_ * pp_ - py_ * tp_) / det;
  const double b = (py_ * tt_ - ty_ * tp_) / det;
  if (!(a > 0) || !std::isfinite(b)) {
    return;
  }
  // b's standard error from the residuals (each frame spends one sample on
  // its mean, and a and b two more): a pixel term the noise could have made
  // is no measurement (sort-first's equal strips hold nearly equal pixels,
  // so there it often is not).
  const double residual = std::max(0.0, yy_ - a * ty_ - b * py_);
  const double dof = samples_ - frames_ - 2;
  if (!(dof > 0)) {
    return;
  }
  const double seB = std::sqrt(residual / dof * tt_ / det);
  if (!(std::abs(b) >= 2 * seB)) {
    return;
  }
  weight_ = std::clamp(b / a, 0.0, kMaxWeight);
  fitted_ = true;
}

} // namespace loadbalance
