#pragma once
// FillFit: the fill weight (BalancerOptions::fillWeight) measured on the run
// itself. Every rank-frame a balancer sees is one sample of
//   draw ms = a x triangles + b x pixels + c
// (RankReport: drawMs, triangles, pixels; c: what a rank spends per frame
// whatever it draws), fitted by least squares with older samples forgotten
// geometrically; the weight is b / a, the triangles a pixel of a tile's
// screen rectangle costs on this machine, GL and viewport. Until the
// samples determine it (enough of them, spread in both triangles and
// pixels, a > 0, and b at least twice its standard error) the weight is
// the fallback. Pure code, one thread.

#include <loadbalance/Balancer.h>

#include <array>
#include <vector>

namespace loadbalance {

class FillFit {
public:
  // `forgetting`: the weight a sample keeps per later rank-frame (0 < f <= 1).
  explicit FillFit(double fallback, double forgetting = 0.99);
  // One frame's reports (reports with non-finite or negative figures, or
  // nothing drawn, are skipped).
  void add(const std::vector<RankReport>& reports);
  // b / a, within [0, kMaxWeight]; the fallback while the fit is undetermined.
  double weight() const { return weight_; }
  bool fitted() const { return fitted_; }
  double samples() const { return samples_; }
  static constexpr double kMaxWeight = 10;
  static constexpr int kMinSamples = 8;

private:
  void refit();
  double fallback_, forgetting_;
  std::array<std::array<double, 3>, 3> xx_{}; // sums of x x^T, x = (triangles, pixels, 1)
  std::array<double, 3> xy_{};                // sums of x * draw ms
  double yy_ = 0;                             // sum of draw ms squared
  double samples_ = 0;                        // forgotten count
  int seen_ = 0;                              // rank-frames added
  double weight_;
  bool fitted_ = false;
};

} // namespace loadbalance
